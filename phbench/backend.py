"""What a backend plugin provides: arrays, autodiff and ODE integration.

A backend is constructed with a dtype (``float32`` or ``float64``) and a device (``cpu`` by
default; ``cuda``/``gpu`` when present and asked for). Systems and controllers see only its
array namespace ``xp``; the core uses its autodiff and integrators.

Fixed-step ``rk4`` is the same Butcher tableau on every backend: Kutta's 3/8 rule (the
tableau of torchdiffeq's ``rk4``), fourth order::

    0   |
    1/3 | 1/3
    2/3 | -1/3  1
    1   | 1    -1    1
    ----+----------------------
        | 1/8  3/8  3/8  1/8

``dopri5`` is the adaptive Dormand-Prince 5(4) pair with ``rtol``/``atol``.

Backpropagation through N rk4 steps may keep what every step computed (the field's four
stages and everything inside them) for the backward pass, memory O(N B) times the size of
the field's work (torchdiffeq does; diffrax keeps each step's state and recomputes the
step). With ``checkpoint_steps=S`` a backend with the trait ``supports_checkpoint_steps``
backpropagates through segments of S steps (the last one shorter when S does not divide N),
running a segment's forward pass again from its first state when the backward pass
reaches it: besides the N + 1 states it returns, it keeps one segment's work at a time,
for one more forward pass and the same values and gradients.
"""

from __future__ import annotations

import contextlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, Literal

import numpy as np

from phbench.errors import PhbenchError
from phbench.nn import tree_map
from phbench.optim import Optimizer, OptimizerSettings

Array = Any
Method = Literal["rk4", "dopri5"]
METHODS: tuple[str, ...] = ("rk4", "dopri5")
DTYPES: tuple[str, ...] = ("float32", "float64")

#: Environment variable: CPU cores each optimizer step is split over, read by a backend
#: that can split one (the jax plugin's ``shards``); ``phbench sweep --shards N`` sets it.
SHARDS_ENV = "PHBENCH_JAX_SHARDS"

#: Kutta's 3/8 rule: (c, a_lower rows, b). Shared by both backends' rk4.
RK4_TABLEAU = {
    "c": (0.0, 1 / 3, 2 / 3, 1.0),
    "a": ((1 / 3,), (-1 / 3, 1.0), (1.0, -1.0, 1.0)),
    "b": (1 / 8, 3 / 8, 3 / 8, 1 / 8),
}


class Backend(ABC):
    """Base class of backend plugins.

    Class attributes:
        name: the plugin name.
        library: the array library it wraps (for provenance).
        supports_checkpoint_steps: whether ``odeint`` takes ``checkpoint_steps`` (see the
            module); a backend without it is never passed the keyword.

    Attributes:
        dtype: ``float32`` or ``float64``.
        device: the device string the arrays live on.
        xp: the array-API namespace handed to systems and controllers. It may also offer
            ``softplus(x)``, a fused log(1 + e^x) equal to ``phbench.nn.softplus`` within
            rounding, which the networks then call instead of composing it.
    """

    name: ClassVar[str]
    library: ClassVar[str]
    supports_checkpoint_steps: ClassVar[bool] = False

    def __init__(self, dtype: str = "float64", device: str = "cpu") -> None:
        if dtype not in DTYPES:
            raise PhbenchError(f"dtype must be one of {', '.join(DTYPES)}, got {dtype!r}")
        self.dtype = dtype
        self.device = device
        self.xp: Any = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dtype={self.dtype!r}, device={self.device!r})"

    @property
    def numpy_dtype(self) -> np.dtype:
        return np.dtype(self.dtype)

    def program_key(self) -> tuple[Any, ...]:
        """What a program compiled by this backend depends on besides its arguments: two
        backends with equal keys can run each other's compiled programs
        (``phbench.programs``). By default the class, dtype and device; a backend with
        more settings that change its programs adds them."""
        return (type(self), self.dtype, self.device)

    @abstractmethod
    def versions(self) -> dict[str, str]:
        """Library name -> version, for provenance."""

    # -- arrays -------------------------------------------------------------------------
    @abstractmethod
    def asarray(self, value: Any) -> Array:
        """A backend array of this backend's dtype and device from numpy or Python data."""

    @abstractmethod
    def to_numpy(self, value: Array) -> np.ndarray:
        """A numpy copy of a backend array (detached from any autodiff graph)."""

    # -- autodiff -----------------------------------------------------------------------
    @abstractmethod
    def grad(self, fn: Callable[[Array], Array], x: Array) -> Array:
        """d/dx of sum(fn(x)): for a batched scalar function, the per-sample gradient.

        The result stays differentiable, so it can appear inside a training loss.
        """

    @abstractmethod
    def value_and_grad(self, fn: Callable[[Array], Array], x: Array) -> tuple[Array, Array]:
        """(fn(x), d fn / dx) for a scalar-valued fn."""

    # -- integration --------------------------------------------------------------------
    @abstractmethod
    def odeint(
        self,
        f: Callable[[Array, Array, Any], Array],
        z0: Array,
        ts: Sequence[float] | np.ndarray,
        *,
        args: Any = None,
        method: Method = "rk4",
        rtol: float = 1e-7,
        atol: float = 1e-9,
        adjoint: bool = False,
        checkpoint_steps: int | None = None,
    ) -> Array:
        """Integrate dz/dt = f(t, z, args) from z0 (B, d); return z at every time in ts.

        ``args`` holds the parameters the vector field depends on (a dict, list or tuple
        of arrays, nested as needed): the adjoint differentiates with respect to them.

        For ``rk4`` the steps are exactly the intervals of ``ts`` (pass a uniform grid);
        for ``dopri5`` the solver chooses its steps and reports z at ``ts``.
        ``adjoint=True`` computes gradients by the continuous adjoint (backsolve) instead
        of backpropagating through the solver's operations. ``checkpoint_steps=S`` (rk4
        without the adjoint, a backend that ``supports_checkpoint_steps``; see the module)
        backpropagates through segments of S steps, each recomputed in the backward pass;
        None stores every step.

        Returns:
            array of shape (len(ts), B, d).
        """

    @staticmethod
    def check_checkpoint_steps(checkpoint_steps: int | None, method: str, adjoint: bool) -> None:
        """A ``PhbenchError`` unless ``checkpoint_steps`` is None or a positive number of rk4
        steps, asked for with ``rk4`` and without the adjoint (``odeint``)."""
        if checkpoint_steps is None:
            return
        if isinstance(checkpoint_steps, bool) or not isinstance(checkpoint_steps, int):
            raise PhbenchError(f"checkpoint_steps must be an integer, got {checkpoint_steps!r}")
        if checkpoint_steps < 1:
            raise PhbenchError(f"checkpoint_steps must be at least 1, got {checkpoint_steps}")
        if method != "rk4":
            raise PhbenchError(
                f"checkpoint_steps segments rk4's fixed steps; method {method!r} chooses its own"
            )
        if adjoint:
            raise PhbenchError(
                "checkpoint_steps recomputes the steps backpropagation stores; the adjoint "
                "stores none"
            )

    @abstractmethod
    def jit(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        """A compiled version of fn where the backend compiles (jax.jit); else fn."""

    @abstractmethod
    def stop_gradient(self, x: Array) -> Array:
        """x in value, with zero derivative (torch ``detach``, ``jax.lax.stop_gradient``)."""

    def no_graph(self) -> contextlib.AbstractContextManager[Any]:
        """A context that records no autodiff graph, for forward-only work: a rollout then
        keeps no graph of the whole trajectory (``grad`` inside it still works). By default
        nothing, for libraries that differentiate only what they are asked to."""
        return contextlib.nullcontext()

    @classmethod
    def limit_threads(cls) -> None:
        """Make the library use one intra-op thread in this process from now on; called in
        every sweep worker before it runs anything, so that N workers use N cores. By
        default nothing."""
        return None

    # -- training -----------------------------------------------------------------------
    @abstractmethod
    def parameters(self, tree: Any) -> Any:
        """Trainable backend arrays from a nested dict/list of numpy arrays."""

    def parameters_to_numpy(self, tree: Any) -> Any:
        """The numpy values of a parameter tree (for saving and cross-backend loading)."""
        return tree_map(self.to_numpy, tree)

    @abstractmethod
    def optimizer(
        self,
        loss_fn: Callable[..., Array],
        params: Any,
        settings: OptimizerSettings,
        drop_rows: bool = False,
    ) -> Optimizer:
        """An optimizer of ``loss_fn(params, *batch)``; compiled once per batch shape on JAX.

        ``drop_rows``: ``loss_fn`` is a mean over the rows of its batch (the leading axis of
        every batch array), and a step whose gradient is not finite is taken again row by
        row, leaving out the rows whose loss or gradient is not finite (``Optimizer``)."""

    # -- randomness ---------------------------------------------------------------------
    @abstractmethod
    def key(self, seed: int) -> Any:
        """A random key (jax PRNGKey, torch Generator) from an integer seed."""

    @abstractmethod
    def uniform(self, key: Any, shape: tuple[int, ...], low: float, high: float) -> Array:
        """Samples from U(low, high) with the given key."""


def check_method(method: str) -> None:
    if method not in METHODS:
        raise PhbenchError(f"ODE method must be one of {', '.join(METHODS)}, got {method!r}")


def time_grid(horizon: float, dt: float) -> np.ndarray:
    """The uniform grid 0, dt, ..., horizon; horizon must be a whole number of steps."""
    if not horizon > 0:
        raise PhbenchError(f"horizon T must be positive, got {horizon!r}")
    if not dt > 0:
        raise PhbenchError(f"time step dt must be positive, got {dt!r}")
    steps = round(horizon / dt)
    if steps < 1 or abs(steps * dt - horizon) > 1e-9 * max(1.0, horizon):
        raise PhbenchError(f"horizon T={horizon} is not a whole number of steps dt={dt}")
    return np.arange(steps + 1, dtype=float) * dt
