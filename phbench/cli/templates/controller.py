"""The skeleton of a controller plugin: potential compensation, a fixed spring and trained
damping on the passive output, to edit.

``MODULE`` is the law ``phbench_NAME.py`` with its traits declared, ``TEST`` a test of the
law itself (at rest only the shaped spring acts), ``SWEEP`` a short policy sweep of it next
to the built-in ``pd_plus``; placeholders ``$name``, ``$cls`` (see ``phbench.cli.templates``).
"""

from __future__ import annotations

from string import Template

MODULE = Template('''\
"""$name: a phbench controller plugin. Edit the law; keep the interface.

    u = g^+ (dV/dq - Kp e) - Kd y,   e = q - q* (wrapped where periodic),   y = g^T qdot

on a fully actuated plant (m = n, g^+ = g^-1): g u cancels the gravity and spring forces
dV/dq, adds the spring -Kp e towards the target and damps through the passive output y.
The closed loop is port-Hamiltonian with the energy

    H_d(z) = 1/2 p^T M^-1(q) p + 1/2 e^T Kp e,   dH_d/dt = -qdot^T (D + g Kd g^T) qdot <= 0,

so it is passive and injects the damping K = Kd through the input port. Kp (n,) is fixed
(under a key listed in ``constants``: never trained); Kd = exp(log_kd) (m,) is trained.
States z = (q, p) come in batches (B, 2n) with q (B, n); u is (B, m); t is a scalar array.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from phbench import (
    Controller,
    PortHamiltonian,
    Task,
    diagonal_matrices,
    hookimpl,
    left_pseudo_inverse_apply,
    target_error,
)


class $cls(Controller):
    name = "$name"
    passive = True  # passive w.r.t. desired_energy: dH_d/dt <= 0 along the closed loop
    injects_damping = True  # injected_damping gives K: the stability certificate applies
    needs_full_actuation = True  # cancelling dV/dq needs g invertible: refuses m < n
    constants = ("kp",)  # parameter keys that are never trained

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        # numpy arrays; draw anything random from rng (the same numbers on every backend)
        return {
            "kp": np.full(ph.n, 4.0),  # Kp, fixed: N m/rad or N/m per coordinate
            "log_kd": np.zeros(ph.m),  # Kd = exp(log_kd) > 0 however training moves it
        }

    def control(self, t: Any, z: Any, params: Any, ph: PortHamiltonian, task: Task) -> Any:
        xp = ph.xp
        q, _ = ph.split(z)
        dv_dq = ph.backend.grad(lambda x: ph.system.potential(xp, x), q)  # dV/dq (B, n)
        force = dv_dq - params["kp"] * target_error(xp, ph, q, task)  # (B, n)
        compensation = left_pseudo_inverse_apply(xp, ph.system.input_matrix(xp, q), force)
        return compensation - xp.exp(params["log_kd"]) * ph.passive_output(z)  # (B, m)

    def desired_energy(self, z: Any, params: Any, ph: PortHamiltonian, task: Task) -> Any:
        q, _ = ph.split(z)
        error = target_error(ph.xp, ph, q, task)
        return ph.kinetic_energy(z) + 0.5 * ph.xp.sum(params["kp"] * error**2, axis=-1)

    def injected_damping(self, t: Any, z: Any, params: Any, ph: PortHamiltonian, task: Task) -> Any:
        gains = ph.xp.exp(params["log_kd"]) * ph.xp.ones_like(z[:, : ph.m])  # (B, m)
        return diagonal_matrices(ph.xp, gains)  # K = diag(Kd), (B, m, m)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [$cls]
''')

TEST = Template('''\
"""The controller's own law, beside the contract kit's generic checks."""

import numpy as np
from phbench import PortHamiltonian, default_registry
from phbench_$name import $cls


def test_at_rest_only_the_shaped_spring_acts() -> None:
    """With p = 0 the compensation cancels dV/dq and y = 0, so pdot = -Kp (q - q*)."""
    registry = default_registry()
    ph = PortHamiltonian(registry.system("two_link"), registry.reference_backend())
    task = ph.system.task("swingup")
    controller = $cls()
    tree = controller.init_params(np.random.default_rng(0), ph, task)
    q = np.asarray(task.target_q) + np.random.default_rng(1).uniform(-1.0, 1.0, (5, ph.n))
    z = ph.backend.asarray(np.concatenate([q, np.zeros_like(q)], axis=1))
    u = controller.control(ph.backend.asarray(0.0), z, ph.backend.parameters(tree), ph, task)
    pdot = ph.backend.to_numpy(ph.dynamics(z, u))[:, ph.n :]
    np.testing.assert_allclose(pdot, -tree["kp"] * (q - task.target_q), atol=1e-10)
''')

SWEEP = Template("""\
# $name next to pd_plus on the torsional pendulum's swing-up: 2 controllers x 2 seeds = 4
# short training runs, each evaluated on the plant.
#   phbench sweep sweep.yaml --workers 1 && phbench report results/$name-sweep
# For a study: more iters and test states, gain_grid: true (pd_plus starts from the best
# point of its gain grid) and certificate: true (the stability certificate), both slower.
name: $name-sweep
experiment: {kind: policy}
base:
  system: {name: torsional}
  task: swingup
  backend: {name: torch, dtype: float64}
  options:
    controller: $name
    iters: 10             # optimizer steps, each on a batch of initial states
    batch: 8
    horizon: 1.0          # s, training rollouts
    test: 16              # initial states of the evaluation on the plant
    eval_horizon: 2.0     # s
    saved_trajectories: 4
    record_states: 2
    gain_grid: false
    certificate: false
sweep:
  grid:
    base.options.controller: [$name, pd_plus]
  seeds: [0, 1]
""")
