"""The skeleton of a system plugin: a damped mass on a linear spring, to edit.

``MODULE`` is the plant ``phbench_NAME.py`` with every declaration commented, ``TEST`` a test
of its own physics (the undamped period), ``SWEEP`` a simulate sweep of it next to the
built-in ``torsional``; placeholders ``$name``, ``$cls`` (see ``phbench.cli.templates``).
"""

from __future__ import annotations

from string import Template

MODULE = Template('''\
"""$name: a phbench system plugin. Edit the physics; keep the interface.

    H(q, p) = p^2 / (2 m) + 1/2 k q^2,   g(q) = 1,   D = c

q in m (a position, not an angle), p = m qdot in kg m/s, u a force in N. Each function
receives the backend's array namespace xp and a batch q of shape (B, n) and returns arrays
batched over B: M^-1 (B, n, n), V (B,), g (B, n, m), D (B, n, n).
"""

from __future__ import annotations

from typing import Any

from phbench import Parameter, System, Task, constant_matrix, hookimpl


class $cls(System):
    name = "$name"
    n = 1  # degrees of freedom: q and p in R^n
    m = 1  # inputs: u in R^m
    angles = (False,)  # per coordinate: is q_i an angle (rad)?
    periodic = (False,)  # per coordinate: are the dynamics 2 pi-periodic in q_i?
    # name -> Parameter(default, unit, meaning, low=..., high=..., admissible=...): a run
    # with a value outside ``admissible`` (positive, nonnegative or real) is refused.
    parameters = {
        "mass": Parameter(1.0, "kg", "moving mass m", 0.8, 1.2, admissible="positive"),
        "stiffness": Parameter(1.0, "N/m", "spring constant k", 0.8, 1.2, admissible="nonnegative"),
        "friction": Parameter(0.1, "N s/m", "damping c", 0.05, 0.15, admissible="nonnegative"),
    }
    # name -> Task(name, target q*, q0 box, qdot0 box, doc, cost): a box is one (low, high)
    # pair or one pair per coordinate, low == high fixes it; cost "likelihood" (L1 effort)
    # or "quadratic" (quadratic effort), see phbench.policy.costs.
    tasks = {
        "regulation": Task(
            "regulation", (0.0,), (-1.0, 1.0), (-1.0, 1.0), "regulate to rest", cost="likelihood"
        ),
        "setpoint": Task(
            "setpoint", (0.5,), (-1.0, 1.0), (0.0, 0.0), "hold q* = 0.5 m from rest"
        ),
    }

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0 / self.mass]])

    def potential(self, xp: Any, q: Any) -> Any:
        return 0.5 * self.stiffness * q[:, 0] ** 2

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0]])

    def damping(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[self.friction]])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [$cls]
''')

TEST = Template('''\
"""The plant's own physics, beside the contract kit's generic checks."""

import math

import numpy as np

from phbench import PortHamiltonian, constant_input_rollout, default_registry, time_grid


def test_undamped_period_is_two_pi_sqrt_m_over_k() -> None:
    """Without friction the oscillator returns to its start after T = 2 pi sqrt(m / k)."""
    registry = default_registry()
    system = registry.system("$name", mass=2.0, stiffness=0.5, friction=0.0)
    ph = PortHamiltonian(system, registry.reference_backend())
    period = 2 * math.pi * math.sqrt(2.0 / 0.5)
    ts = time_grid(period, period / 1000)
    z0 = ph.backend.asarray([[0.3, 0.0]])
    traj = constant_input_rollout(ph, ts)(z0, ph.backend.asarray([[0.0]]))
    np.testing.assert_allclose(ph.backend.to_numpy(traj[-1]), [[0.3, 0.0]], atol=1e-8)
''')

SWEEP = Template("""\
# Constant-input rollouts of $name next to a built-in plant: 2 systems x 2 seeds = 4 runs.
#   phbench sweep sweep.yaml --workers 1 && phbench summary results/$name-sweep
name: $name-sweep
experiment: {kind: simulate}
base:
  system: {name: $name, parameters: sample}
  task: regulation
  backend: {name: torch, dtype: float64}
  options: {batch: 2, horizon: 1.0, dt: 0.01}
sweep:
  grid:
    base.system.name: [$name, torsional]
  seeds: [0, 1]
""")
