"""The base of the fully actuated gain controllers (``pd_plus``, ``eb_pbc``): ``GainController``.

Its parameters are per-joint log-gains {log_kp (n,), log_kd (m,)}, its desired energy the
quadratic shaped energy H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*) (J) and its rate
the closed form of the power balance (``phbench.control_helpers``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench.control_helpers import (
    gain_params,
    quadratic_shaped_energy,
    quadratic_shaped_energy_rate,
)
from phbench.controller import Controller, require_applicable
from phbench.core import PortHamiltonian
from phbench.system import Task

Array = Any


class GainController(Controller):
    """Base of the fully actuated gain controllers (``pd_plus``, ``eb_pbc``): per-joint
    log-gains, H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*) and its rate from the power
    balance. Subclasses implement ``control`` only."""

    passive = True
    injects_damping = True
    gain_parameters = True
    needs_full_actuation = True
    settings_used = frozenset({"kp", "kd"})

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        require_applicable(self, ph)
        return gain_params(self.settings, ph.n, ph.m)

    def desired_energy(self, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        return quadratic_shaped_energy(z, params, ph, task)

    def desired_energy_rate(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """dH_d/dt along the closed loop, from the power balance (no autodiff of H_d)."""
        return quadratic_shaped_energy_rate(
            self.control(t, z, params, ph, task), z, params, ph, task
        )
