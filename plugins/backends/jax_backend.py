"""The JAX backend: jax.numpy arrays, jax autodiff and diffrax's integrators.

``rk4`` is a diffrax explicit Runge-Kutta solver with Kutta's 3/8 tableau (the same as
torchdiffeq's ``rk4``; see ``phbench.backend``), stepping exactly on the requested grid
(``diffrax.StepTo``); ``dopri5`` is ``diffrax.Dopri5`` with a PID step-size controller;
``adjoint=True`` uses ``diffrax.BacksolveAdjoint``, otherwise gradients backpropagate
through the solver (``RecursiveCheckpointAdjoint``). 64-bit floats are enabled at
construction so ``float64`` is available; arrays are created with the dtype asked for.

``shards=N`` (CPU only) makes JAX show N CPU devices and splits every optimizer step's batch
into N parts along its first axis: each device takes the loss and gradient of one part in
its own thread, then the gradients are averaged, weighted by part size, and one update is
applied. For a loss that is a mean over the batch (every phbench training loss) this is the
same step as on one device, spread over N cores; see ``ShardedJaxOptimizer``. Left unset,
``shards`` comes from the environment variable ``PHBENCH_JAX_SHARDS`` (default 1), which
``phbench sweep --shards N`` sets for its runs: the split changes how a step is computed,
not what it computes, so it is not part of a run's spec.

On CPU, ``xp`` is jax.numpy with phbench's ``matmul``, whose weight gradient at the networks'
narrow layers is a native kernel compiled on first use (``native_kernels``;
``PHBENCH_JAX_NATIVE=0`` turns it off). It also changes how, not what.
"""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from typing import Any

import numpy as np
from phbench_plugins.backends import native_kernels

from phbench import (
    RK4_TABLEAU,
    SHARDS_ENV,
    Backend,
    Method,
    Optimizer,
    OptimizerSettings,
    PhbenchError,
    check_method,
    hookimpl,
    tree_map,
)

#: XLA's CPU options for one intra-op thread (``limit_threads``).
THREAD_FLAGS = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


@cache
def _rk4_solver_class() -> type:
    """A diffrax ERK solver with Kutta's 3/8 tableau (built on first use)."""
    import diffrax

    three_eighths = diffrax.ButcherTableau(
        c=np.asarray(RK4_TABLEAU["c"][1:]),
        b_sol=np.asarray(RK4_TABLEAU["b"]),
        b_error=np.zeros(4),
        a_lower=tuple(np.asarray(row) for row in RK4_TABLEAU["a"]),
    )

    class ThreeEighthsRK4(diffrax.AbstractERK):
        """Kutta's 3/8 rule: fourth order, four stages, no embedded error estimate."""

        tableau = three_eighths
        interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

        def order(self, terms: Any) -> int:
            del terms
            return 4

    return ThreeEighthsRK4


class NativeNamespace:
    """jax.numpy, except ``matmul``: phbench's, whose weight gradient at narrow layers is
    the native CPU kernel (``native_kernels``; the backend's ``xp`` on CPU devices).
    Everything else is looked up on jax.numpy."""

    def __init__(self, jnp: Any) -> None:
        self._jnp = jnp
        self.matmul = native_kernels.matmul

    def __getattr__(self, name: str) -> Any:
        return getattr(self._jnp, name)


class JaxBackend(Backend):
    """JAX + diffrax. Devices: ``cpu`` (default) or ``gpu`` when present; ``shards``: CPU
    devices an optimizer step is split over (see the module)."""

    name = "jax"
    library = "jax"

    def __init__(
        self, dtype: str = "float64", device: str = "cpu", shards: int | None = None
    ) -> None:
        super().__init__(dtype, device)
        import jax

        jax.config.update("jax_enable_x64", True)
        import jax.numpy as jnp

        shards = shards_from_environment() if shards is None else shards
        self._shard_devices = _cpu_devices(jax, shards) if shards != 1 else None
        try:
            self._device = jax.devices(device.split(":")[0])[0]
        except RuntimeError:
            raise PhbenchError(f"device {device!r} asked for, but jax sees none") from None
        self._jax = jax
        self._jnp_dtype = getattr(jnp, dtype)
        # the native kernel is a CPU custom call: other devices keep jax.numpy's own matmul
        self.xp = NativeNamespace(jnp) if self._device.platform == "cpu" else jnp

    def versions(self) -> dict[str, str]:
        import diffrax

        return {"jax": self._jax.__version__, "diffrax": diffrax.__version__}

    def asarray(self, value: Any) -> Any:
        array = self.xp.asarray(value, dtype=self._jnp_dtype)
        return self._jax.device_put(array, self._device)

    def to_numpy(self, value: Any) -> np.ndarray:
        return np.asarray(value)

    def grad(self, fn: Callable[[Any], Any], x: Any) -> Any:
        return self._jax.grad(lambda y: fn(y).sum())(x)

    def value_and_grad(self, fn: Callable[[Any], Any], x: Any) -> tuple[Any, Any]:
        return self._jax.value_and_grad(fn)(x)

    def odeint(
        self,
        f: Callable[[Any, Any, Any], Any],
        z0: Any,
        ts: Sequence[float] | np.ndarray,
        *,
        args: Any = None,
        method: Method = "rk4",
        rtol: float = 1e-7,
        atol: float = 1e-9,
        adjoint: bool = False,
    ) -> Any:
        import diffrax
        import equinox

        check_method(method)
        t = self.asarray(np.asarray(ts, dtype=float))
        fixed = method == "rk4"
        if fixed:
            solver = _rk4_solver_class()()
            controller = diffrax.StepTo(ts=t)
            max_steps = len(t)
            # The backsolve runs backwards over each interval of ts in turn, where
            # StepTo(ts) (increasing, from t0 to t1) does not apply: there one constant
            # step as long as the horizon, clipped to the interval, is one rk4 step per
            # interval, as on the forward pass.
            backward = {"stepsize_controller": diffrax.ConstantStepSize(), "dt0": t[0] - t[-1]}
        else:
            solver = diffrax.Dopri5()
            controller = diffrax.PIDController(rtol=rtol, atol=atol)
            max_steps = 1_000_000
            backward = {}
        if adjoint:
            # the backsolve differentiates through the term's arrays and args only: values
            # the field closes over (parameters traced by the caller) become the term's
            f = equinox.filter_closure_convert(f, t[0], z0, args)
        solution = diffrax.diffeqsolve(
            diffrax.ODETerm(f),
            solver,
            t0=t[0],
            t1=t[-1],
            dt0=None,
            y0=z0,
            args=args,
            saveat=diffrax.SaveAt(ts=t),
            stepsize_controller=controller,
            adjoint=(
                diffrax.BacksolveAdjoint(**backward)
                if adjoint
                # rk4 keeps every step for the backward pass (no recomputation: its step count
                # is known); dopri5 lets diffrax choose its checkpoints
                else diffrax.RecursiveCheckpointAdjoint(checkpoints=max_steps if fixed else None)
            ),
            max_steps=max_steps,
        )
        return solution.ys

    def jit(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        return self._jax.jit(fn)

    def stop_gradient(self, x: Any) -> Any:
        return self._jax.lax.stop_gradient(x)

    def program_key(self) -> tuple[Any, ...]:
        shards = 1 if self._shard_devices is None else len(self._shard_devices)
        return (*super().program_key(), shards)

    @classmethod
    def limit_threads(cls) -> None:
        # read by XLA when jax starts; a jax already started keeps its threads
        os.environ["XLA_FLAGS"] = THREAD_FLAGS

    def parameters(self, tree: Any) -> Any:
        return tree_map(self.asarray, tree)

    def optimizer(
        self,
        loss_fn: Callable[..., Any],
        params: Any,
        settings: OptimizerSettings,
        drop_rows: bool = False,
    ) -> Optimizer:
        if self._shard_devices is None:
            return JaxOptimizer(loss_fn, params, settings, drop_rows)
        return ShardedJaxOptimizer(loss_fn, params, settings, self._shard_devices, drop_rows)

    def key(self, seed: int) -> Any:
        return self._jax.random.PRNGKey(int(seed))

    def uniform(self, key: Any, shape: tuple[int, ...], low: float, high: float) -> Any:
        return self._jax.random.uniform(key, shape, dtype=self._jnp_dtype, minval=low, maxval=high)


def shards_from_environment() -> int:
    """The ``PHBENCH_JAX_SHARDS`` environment variable as a positive integer (unset: 1)."""
    text = os.environ.get(SHARDS_ENV, "1").strip() or "1"
    if not text.isdigit() or int(text) < 1:
        raise PhbenchError(f"{SHARDS_ENV} must be a positive integer, got {text!r}")
    return int(text)


def _cpu_devices(jax: Any, count: int) -> list[Any]:
    """``count`` CPU devices; JAX is asked for them if it has not started yet."""
    if count < 1:
        raise PhbenchError(f"shards must be at least 1, got {count}")
    # asks for more CPU devices, never fewer than asked for before; once jax has started the
    # update raises: the devices it has are all there are
    if jax.config.jax_num_cpu_devices < count:
        with contextlib.suppress(RuntimeError):
            jax.config.update("jax_num_cpu_devices", count)
    devices = jax.devices("cpu")
    if len(devices) < count:
        raise PhbenchError(
            f"shards={count} needs {count} CPU devices but jax has {len(devices)}: create "
            f"the backend before anything else uses jax, or set "
            f"XLA_FLAGS=--xla_force_host_platform_device_count={count}"
        )
    return devices[:count]


@cache
def _thread_pool(count: int) -> ThreadPoolExecutor:
    """One pool of ``count`` threads per process, shared by every sharded optimizer (a
    co-learning run makes many optimizers; each would otherwise keep its own idle threads)."""
    return ThreadPoolExecutor(count, thread_name_prefix="phbench-shard")


def _committed_state(jax: Any, state: Any, params: Any) -> Any:
    """The optimizer state placed on the parameters' device. optax creates some leaves (Adam's
    step count) uncommitted; after the first step they are committed, and jit would compile
    the step a second time for the changed placement."""
    leaves = jax.tree.leaves(params)
    return jax.device_put(state, leaves[0].sharding) if leaves else state


#: ``apply_if_finite``'s count of consecutive rejected steps after which it would apply one
NEVER_GIVE_UP = 2**30


def _transform(settings: OptimizerSettings, params: Any) -> Any:
    """The optax transformation of the settings for the parameter tree ``params`` (see
    ``JaxOptimizer``)."""
    import optax

    if settings.steps is None:
        learning_rate: Any = settings.lr
    else:
        learning_rate = optax.cosine_decay_schedule(
            settings.lr, settings.steps, alpha=settings.final_lr / settings.lr
        )
    moments = optax.scale_by_adam() if settings.name == "adam" else optax.scale_by_radam()
    clipping = [] if settings.clip is None else [optax.clip_by_global_norm(settings.clip)]
    chain = optax.chain(
        *clipping,
        optax.add_decayed_weights(settings.weight_decay),
        moments,
        optax.scale_by_learning_rate(learning_rate),
        *_group_scaling(settings, params),
    )
    # a non-finite gradient changes nothing (``Optimizer.skipped``); the caller decides
    # when to give up, so the wrapper never does
    return optax.apply_if_finite(chain, max_consecutive_errors=NEVER_GIVE_UP)


def _group_scaling(settings: OptimizerSettings, params: Any) -> list[Any]:
    """The transformations to chain after the learning rate lr_k: without groups none, with
    them one multiplying the update of every leaf under a ``settings.groups`` key by
    lr_g / lr (so it steps at lr_g lr_k / lr) and every other leaf's by 1."""
    import jax
    import optax

    if not settings.groups:
        return []
    settings.check_groups(params)
    factors = {
        key: tree_map(lambda _, key=key: settings.lr_of(key) / settings.lr, value)
        for key, value in params.items()
    }
    return [
        optax.stateless(
            lambda updates, _: jax.tree.map(lambda update, f: update * f, updates, factors)
        )
    ]


def _skipped(state: Any) -> int:
    """Steps the ``apply_if_finite`` state has rejected so far."""
    return int(state.total_notfinite)


def _rows(batch: Sequence[Any]) -> int:
    """B, the rows of a batch: the leading axis of its arrays (1 for scalars or no batch)."""
    import jax

    leaves = jax.tree.leaves(batch)
    return int(leaves[0].shape[0]) if leaves and leaves[0].ndim else 1


def _value_and_grad(loss_fn: Callable[..., Any], drop_rows: bool) -> Callable[..., Any]:
    """``f(params, *batch) -> (loss, grads, kept)``: the loss, its gradient and K, the rows
    they are the mean over, in the loss's dtype (B; with ``drop_rows``, fewer on a step
    whose batch gradient is not finite: see ``phbench.Optimizer``). Traceable: the
    row-by-row pass is a ``lax.cond`` branch, computed only when the batch gradient is not
    finite."""
    import jax
    import jax.numpy as jnp

    value_and_grad = jax.value_and_grad(loss_fn)

    def whole(params: Any, *batch: Any) -> tuple[Any, Any, Any]:
        loss, grads = value_and_grad(params, *batch)
        return loss, grads, jnp.asarray(_rows(batch), loss.dtype)

    if not drop_rows:
        return whole

    def by_rows(params: Any, *batch: Any) -> tuple[Any, Any, Any]:
        # each row as a batch of one: l_b and its gradient, for b = 1..B
        singles = jax.tree.map(lambda array: array[:, None], batch)
        in_axes = (None, *(0 for _ in batch))
        losses, grads = jax.vmap(value_and_grad, in_axes=in_axes)(params, *singles)
        kept = jnp.isfinite(losses)
        for leaf in jax.tree.leaves(grads):
            kept = kept & jnp.all(jnp.isfinite(leaf.reshape(leaf.shape[0], -1)), axis=1)
        count = jnp.sum(kept)
        # no finite row: NaN weights make a NaN gradient, and the step is skipped
        weights = jnp.where(count > 0, kept / jnp.maximum(count, 1), jnp.nan).astype(losses.dtype)

        def mean(values: Any) -> Any:
            mask = kept.reshape(kept.shape + (1,) * (values.ndim - 1))
            return jnp.tensordot(weights, jnp.where(mask, values, 0.0), axes=1)

        return mean(losses), jax.tree.map(mean, grads), count.astype(losses.dtype)

    def guarded(params: Any, *batch: Any) -> tuple[Any, Any, Any]:
        loss, grads, rows = whole(params, *batch)
        leaves = jax.tree.leaves((loss, grads))
        finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(leaf)) for leaf in leaves]))

        def again() -> tuple[Any, Any, Any]:
            kept_loss, kept_grads, count = by_rows(params, *batch)
            # with no row kept the step reports the batch loss, as an all-skipped step does
            return jnp.where(count > 0, kept_loss, loss).astype(loss.dtype), kept_grads, count

        return jax.lax.cond(finite, lambda: (loss, grads, rows), again)

    return guarded


class JaxOptimizer(Optimizer):
    """optax: clip_by_global_norm (optional) -> add_decayed_weights (coupled L2) ->
    scale_by_adam / scale_by_radam -> learning rate (constant or cosine_decay_schedule) ->
    lr_g / lr on the leaves of each parameter group (``settings.groups``), inside
    ``apply_if_finite``; the whole step is one jax.jit."""

    def __init__(
        self,
        loss_fn: Callable[..., Any],
        params: Any,
        settings: OptimizerSettings,
        drop_rows: bool = False,
    ) -> None:
        import jax
        import optax

        transform = _transform(settings, params)
        self.params = params
        self.dropped = 0
        self._state = _committed_state(jax, transform.init(params), params)
        value_and_grad = _value_and_grad(loss_fn, drop_rows)

        def update(params: Any, state: Any, *batch: Any) -> tuple[Any, Any, Any, Any]:
            loss, grads, kept = value_and_grad(params, *batch)
            updates, state = transform.update(grads, state, params)
            return optax.apply_updates(params, updates), state, loss, kept

        self._update = jax.jit(update)

    def step(self, *batch: Any) -> float:
        self.params, self._state, loss, kept = self._update(self.params, self._state, *batch)
        self.dropped += _rows(batch) - round(float(kept))
        return float(loss)

    @property
    def skipped(self) -> int:
        return _skipped(self._state)


class ShardedJaxOptimizer(Optimizer):
    """The ``JaxOptimizer`` step with its batch split over several CPU devices.

    For a batch of B rows split into N consecutive parts of B_k rows (k = 1..N, as equal as
    the rows allow), part k's loss L_k and gradient g_k are computed on device k, in a
    thread of its own (JAX releases the GIL while a device computes); then on the first
    device

        L = sum_k (B_k / B) L_k,   g = sum_k (B_k / B) g_k,

    which is the loss and gradient of the whole batch when the loss is a mean over the rows,
    and one update of the same optax transformation is applied. With ``drop_rows`` B_k is
    the rows part k kept. ``params`` stay on the first device; the other devices get a copy
    at every step.
    """

    def __init__(
        self,
        loss_fn: Callable[..., Any],
        params: Any,
        settings: OptimizerSettings,
        devices: Sequence[Any],
        drop_rows: bool = False,
    ) -> None:
        import jax
        import jax.numpy as jnp
        import optax

        transform = _transform(settings, params)
        self.params = params
        self.dropped = 0
        self._state = _committed_state(jax, transform.init(params), params)
        self._devices = list(devices)
        self._jax = jax
        self._threads = _thread_pool(len(self._devices))
        self._loss_and_grad = jax.jit(_value_and_grad(loss_fn, drop_rows))

        def update(params: Any, state: Any, sizes: Any, kept: Any, losses: Any, grads: Any) -> Any:
            total = sum(kept)  # 0: every weight 0 / 0 = NaN, and the step is skipped

            def mean(parts: Sequence[Any]) -> Any:
                # a part that kept no row has a NaN gradient: its weight 0 must not meet it
                return sum(
                    jnp.where(rows > 0, part, 0.0) * rows / total
                    for rows, part in zip(kept, parts, strict=True)
                )

            loss = jnp.where(
                total > 0,
                mean(losses),
                sum(s * value for s, value in zip(sizes, losses, strict=True)),
            )
            updates, state = transform.update(
                jax.tree.map(lambda *g: mean(g), *grads), state, params
            )
            return optax.apply_updates(params, updates), state, loss, total

        self._update = jax.jit(update)

    def _part(self, device: Any, params: Any, arrays: Sequence[Any]) -> tuple[Any, Any, Any]:
        jax = self._jax
        local = jax.device_put((params, tuple(arrays)), device)
        return jax.block_until_ready(self._loss_and_grad(local[0], *local[1]))

    def step(self, *batch: Any) -> float:
        jax = self._jax
        rows = _rows(batch)
        bounds = list(itertools.pairwise(np.linspace(0, rows, len(self._devices) + 1).round()))
        futures = [
            self._threads.submit(
                self._part,
                device,
                self.params,
                jax.tree.map(lambda array, a=int(start), b=int(stop): array[a:b], batch),
            )
            for device, (start, stop) in zip(self._devices, bounds, strict=True)
        ]
        results = jax.device_put([future.result() for future in futures], self._devices[0])
        losses, grads, kept = zip(*results, strict=True)
        sizes = [float(stop - start) / rows for start, stop in bounds]
        self.params, self._state, loss, total = self._update(
            self.params, self._state, sizes, list(kept), list(losses), list(grads)
        )
        self.dropped += rows - round(float(total))
        return float(loss)

    @property
    def skipped(self) -> int:
        return _skipped(self._state)


@hookimpl
def phbench_backends() -> list[type[Backend]]:
    return [JaxBackend]
