"""The skeleton of a backend plugin: a wrapper that hands every operation to a built-in
backend, to replace one method at a time.

``MODULE`` is the backend ``phbench_NAME.py`` (every method of ``phbench.Backend``, each
delegating to the built-in ``torch`` backend, so the package runs and passes the kit as
written), ``TEST`` tests of what any backend must do (rk4 of a decay, a gradient),
``SWEEP`` a simulate sweep on it next to ``torch``; placeholders ``$name``, ``$cls`` (see
``phbench.cli.templates``).
"""

from __future__ import annotations

from string import Template

MODULE = Template('''\
"""$name: a phbench backend plugin. Replace the delegation; keep the interface.

As written, every method hands the work to phbench's built-in backend ``BASE``, so the
package installs, runs and passes the contract kit; make it yours one method at a time
(``help(phbench.Backend)`` documents each). Shapes: states z (B, d), time grids ts (T,) in s,
``odeint`` returns (T, B, d); ``grad`` is per sample (B, d) and stays differentiable.
Import your array library inside methods, not at module import, so `phbench list` stays fast.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from phbench import Backend, Method, Optimizer, OptimizerSettings, default_registry, hookimpl

BASE = "torch"  # the built-in backend this one delegates to


class $cls(Backend):
    name = "$name"
    library = "torch"  # the array library the arrays belong to (recorded as provenance)

    def __init__(self, dtype: str = "float64", device: str = "cpu") -> None:
        super().__init__(dtype, device)
        self._base = default_registry().backend(BASE, dtype=dtype, device=device)
        self.xp = self._base.xp  # the array-API namespace systems and controllers compute in

    def versions(self) -> dict[str, str]:
        return self._base.versions()

    def asarray(self, value: Any) -> Any:
        return self._base.asarray(value)  # numpy or Python data -> an array of dtype, device

    def to_numpy(self, value: Any) -> np.ndarray:
        return self._base.to_numpy(value)  # a numpy copy, detached from autodiff

    def grad(self, fn: Any, x: Any) -> Any:
        return self._base.grad(fn, x)  # d/dx sum(fn(x)), (B, d)

    def value_and_grad(self, fn: Any, x: Any) -> tuple[Any, Any]:
        return self._base.value_and_grad(fn, x)  # (fn(x), d fn/dx) for a scalar fn

    def odeint(
        self,
        f: Any,
        z0: Any,
        ts: Any,
        *,
        args: Any = None,
        method: Method = "rk4",
        rtol: float = 1e-7,
        atol: float = 1e-9,
        adjoint: bool = False,
    ) -> Any:
        # dz/dt = f(t, z, args): rk4 (Kutta's 3/8 rule, phbench.RK4_TABLEAU) steps exactly on
        # ts; dopri5 is adaptive with rtol, atol; adjoint differentiates by backsolving
        return self._base.odeint(
            f, z0, ts, args=args, method=method, rtol=rtol, atol=atol, adjoint=adjoint
        )

    def jit(self, fn: Any) -> Any:
        return self._base.jit(fn)  # compiled where the library compiles; else fn itself

    def stop_gradient(self, x: Any) -> Any:
        return self._base.stop_gradient(x)  # x in value, zero derivative

    def no_graph(self) -> Any:
        return self._base.no_graph()  # a context for forward-only work

    @classmethod
    def limit_threads(cls) -> None:
        default_registry().info("backend", BASE).factory.limit_threads()  # one thread

    def parameters(self, tree: Any) -> Any:
        return self._base.parameters(tree)  # trainable arrays from a tree of numpy arrays

    def optimizer(
        self, loss_fn: Any, params: Any, settings: OptimizerSettings, drop_rows: bool = False
    ) -> Optimizer:
        # step(*batch) -> loss; drop_rows: retake a non-finite step without its bad rows
        return self._base.optimizer(loss_fn, params, settings, drop_rows)

    def key(self, seed: int) -> Any:
        return self._base.key(seed)

    def uniform(self, key: Any, shape: tuple[int, ...], low: float, high: float) -> Any:
        return self._base.uniform(key, shape, low, high)


@hookimpl
def phbench_backends() -> list[type[Backend]]:
    return [$cls]
''')

TEST = Template('''\
"""What any backend must do, beside the contract kit's checks on the plants."""

import math

import numpy as np
from phbench import time_grid
from phbench_$name import $cls


def test_rk4_integrates_a_decay() -> None:
    """dz/dt = -z from z = 1 over 1 s in steps of 0.01 s gives e^-1 to rk4's accuracy."""
    backend = $cls()
    ts = time_grid(1.0, 0.01)
    z = backend.odeint(lambda t, z, args: -z, backend.asarray([[1.0]]), ts)
    assert z.shape == (len(ts), 1, 1)
    np.testing.assert_allclose(backend.to_numpy(z)[-1], [[math.exp(-1.0)]], rtol=1e-9)


def test_grad_is_per_sample() -> None:
    """d/dx of sum_i x_i^2, row by row: 2 x."""
    backend = $cls()
    x = backend.asarray([[1.0, -2.0], [0.5, 3.0]])
    gradient = backend.grad(lambda v: backend.xp.sum(v**2, axis=-1), x)
    np.testing.assert_allclose(backend.to_numpy(gradient), 2 * backend.to_numpy(x))
''')

SWEEP = Template("""\
# Constant-input rollouts of the torsional pendulum on $name next to the built-in torch
# backend: 2 backends x 2 seeds = 4 runs.
#   phbench sweep sweep.yaml --workers 1 && phbench summary results/$name-sweep
name: $name-sweep
experiment: {kind: simulate}
base:
  system: {name: torsional, parameters: sample}
  task: regulation
  backend: {name: $name, dtype: float64}
  options: {batch: 2, horizon: 1.0, dt: 0.01}
sweep:
  grid:
    base.backend.name: [$name, torch]
  seeds: [0, 1]
""")
