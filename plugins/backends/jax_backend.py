"""The JAX backend: jax.numpy arrays, jax autodiff, diffrax's integrators and optax.

Its parts: this module is the backend (arrays, devices, autodiff, compilation, the
registration); ``jax_solver`` integrates (``rk4``: Kutta's 3/8 tableau stepping exactly on
the requested grid, as torchdiffeq's ``rk4``; ``dopri5``: adaptive; the backsolve adjoint);
``jax_optimizers`` holds the optimizers (``JaxOptimizer``, ``ShardedJaxOptimizer``); and
``native_kernels`` the CPU kernel of ``matmul``. 64-bit floats are enabled at construction
so ``float64`` is available; arrays are created with the dtype asked for.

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
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from phbench_plugins.backends import native_kernels
from phbench_plugins.backends.jax_optimizers import JaxOptimizer, ShardedJaxOptimizer
from phbench_plugins.backends.jax_solver import solve

from phbench import (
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
    """JAX + diffrax. Devices: ``cpu`` (default) or ``gpu`` when present, ``:k`` for the k-th
    of them (``gpu:1``; 0 by default); every array the backend makes is placed there
    (``asarray``, ``parameters``, ``key``, ``uniform``). ``shards``: CPU
    devices an optimizer step is split over (see the module)."""

    name = "jax"
    library = "jax"
    supports_checkpoint_steps = True

    def __init__(
        self, dtype: str = "float64", device: str = "cpu", shards: int | None = None
    ) -> None:
        super().__init__(dtype, device)
        import jax

        jax.config.update("jax_enable_x64", True)
        import jax.numpy as jnp

        shards = shards_from_environment() if shards is None else shards
        self._shard_devices = _cpu_devices(jax, shards) if shards != 1 else None
        self._device = _named_device(jax, device)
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
        checkpoint_steps: int | None = None,
    ) -> Any:
        check_method(method)
        self.check_checkpoint_steps(checkpoint_steps, method, adjoint)
        t = self.asarray(np.asarray(ts, dtype=float))
        return solve(
            f,
            z0,
            t,
            args=args,
            method=method,
            rtol=rtol,
            atol=atol,
            adjoint=adjoint,
            checkpoint_steps=checkpoint_steps,
        )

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
        return self._jax.device_put(self._jax.random.PRNGKey(int(seed)), self._device)

    def uniform(self, key: Any, shape: tuple[int, ...], low: float, high: float) -> Any:
        return self._jax.random.uniform(key, shape, dtype=self._jnp_dtype, minval=low, maxval=high)


def shards_from_environment() -> int:
    """The ``PHBENCH_JAX_SHARDS`` environment variable as a positive integer (unset: 1)."""
    text = os.environ.get(SHARDS_ENV, "1").strip() or "1"
    if not text.isdigit() or int(text) < 1:
        raise PhbenchError(f"{SHARDS_ENV} must be a positive integer, got {text!r}")
    return int(text)


def _named_device(jax: Any, device: str) -> Any:
    """The jax device named ``platform[:index]`` (``cpu``, ``gpu:1``; index 0 when left
    out); a one-line ``PhbenchError`` when jax has no such device."""
    platform, _, index = device.partition(":")
    if index and not index.isdigit():
        raise PhbenchError(f"device {device!r}: the index after ':' must be a whole number")
    try:
        devices = jax.devices(platform)
    except RuntimeError:
        raise PhbenchError(f"device {device!r} asked for, but jax sees none") from None
    position = int(index or 0)
    if position >= len(devices):
        raise PhbenchError(
            f"device {device!r} asked for, but jax sees {len(devices)} {platform} device(s)"
        )
    return devices[position]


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


@hookimpl
def phbench_backends() -> list[type[Backend]]:
    return [JaxBackend]
