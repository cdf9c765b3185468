"""The optimizers of the JAX backend: optax transformations, one jitted step each.

``JaxOptimizer`` steps on one device. ``ShardedJaxOptimizer`` splits every step's batch into
N parts along its first axis, one per CPU device (``shards=N`` of ``JaxBackend``): each
device takes the loss and gradient of one part in its own thread, then the gradients are
averaged, weighted by part size, and one update is applied. For a loss that is a mean over
the batch (every phbench training loss) this is the same step as on one device, spread over
N cores.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from typing import Any

import numpy as np

from phbench import Optimizer, OptimizerSettings, tree_map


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
