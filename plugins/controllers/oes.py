"""``oes``: the optimal energy-shaping EB-PBC of the paper (eqs. u-theta-f, u-theta-f-theta).

With the added potential V*(q) and the injected damping K*(t, z) >= kappa I,

    u = -G^+ F^T grad_z V*(q) - K*(t, z) g^T dH/dp,     H_d = H + V*,

computed from the model's own F, G and H (``ph``), G^+ = (G^T G)^-1 G^T. Because
grad_z V* = (dV*/dq, 0) and F^T = [[0, -I], [I, -D]], F^T grad_z V* = (0, dV*/dq), so with
G = (0, g) the shaping term reduces to -(g^T g)^-1 g^T dV*/dq (tested). On a fully
actuated model (g invertible, the matching PDE eq. pde-constraints holds) the closed loop is
z' = F_d grad H_d with F_d = F - G K* G^T (eq. closed-loop-Fd), hence (Lemma 1)

    dH_d/dt = -dH/dp^T (D + g K* g^T) dH/dp <= 0.

Networks (units: V* in J, K* in N m s/rad for torque inputs):

- V* = E * phi(q): phi an n -> 64 softplus -> 64 softplus -> 64 tanh -> 1 network (linear
  output), E = ``energy_scale`` (default 2) times the spread of H over the task's initial
  states (J); periodic q_i enter as
  (cos q_i, sin q_i), the others as q_i / s_q,i (``phbench.input_scales``);
- K*, diagonal (m x m, m = n for the built-in systems): ``tz`` (2n + 1) -> 64 softplus ->
  64 softplus -> m, input (q / s_q, p / s_p, t); ``z`` the same without t; ``constant`` one
  parameter per input channel; K* = kappa I + diag(s(.)), s the softplus in value with its
  derivative floored at ``DAMPING_SLOPE_FLOOR`` (``softplus_with_slope_floor``): with plain
  softplus a gain driven to its floor (pre-activations -19 to -11 in a failed planar
  swing-up) passes a gradient of e^x ~ 1e-8 and cannot grow again when the loss later
  needs damping; the floored slope keeps it trainable, and changes no value.
- The time input of ``tz`` is min(t, T), T the training horizon (``time_horizon`` of the
  settings, ``held_time``): scored past T (5 s after training on 3 s), K* keeps the gains it
  learned at T instead of extrapolating its network in t, whose growing gains once pushed
  the closed loop's fastest eigenvalue out of rk4's stability region at dt = 0.02.

The energy unit E matters for training: a swing-up needs an added potential of tens to
hundreds of J (the natural one cancelled where it opposes the target, a new well built),
and the last layer, starting at zero, grows by about the learning rate per step (torsional
swing-up, 300 steps: 0-5 % success without E, 20 % with 1x the spread, 100 % with 2x after
150 steps; docs/controllers.md).

Both last layers start at zero: V* = 0 and K* = (kappa + log 2) I, i.e. training starts from
the natural dynamics with damping injection only.

Speed (the rollout evaluates u at every rk4 stage and the regularizer at every saved state):
dV*/dq is propagated forward through the V* network with its value (tangents of the n
inputs, ``potential_and_gradient``), so no autodiff runs inside the field and the training
gradient is first order; dH/dp = M^-1 p is used directly for the passive output; and
dH_d/dt is evaluated from the power balance, dH/dt = u^T y - dH/dp^T D dH/dp, plus
dV*/dt = dV*/dq . dH/dp, with the u, y and dV*/dq of the same call (no grad H, no second
evaluation of u). Both equal the autodiff expressions (tested).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phbench import (
    Controller,
    PortHamiltonian,
    Task,
    configuration_features,
    configuration_width,
    diagonal_matrices,
    held_time,
    hookimpl,
    input_scales,
    left_pseudo_inverse_apply,
    mlp_apply,
    mlp_apply_with_tangents,
    mlp_init,
    periodic_flags,
    require_applicable,
    softplus_with_slope_floor,
    state_features,
    state_width,
)

Array = Any
POTENTIAL_ACTIVATIONS = ("softplus", "softplus", "tanh", "linear")
#: The damping network's layers; its output goes through ``softplus_with_slope_floor``.
DAMPING_ACTIVATIONS = ("softplus", "softplus", "linear")
#: The least derivative of K* in its network output (or constant parameter), at saturation.
DAMPING_SLOPE_FLOOR = 0.1


class OptimalEnergyShaping(Controller):
    name = "oes"
    passive = True
    settings_used = frozenset({"hidden", "kappa", "damping", "energy_scale", "time_horizon"})
    injects_damping = True
    needs_full_actuation = True  # an arbitrary V*(q) meets the matching condition iff m = n
    constants = ("scales",)

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        require_applicable(self, ph)
        periodic = periodic_flags(ph)
        width = self.settings.hidden
        potential = mlp_init(
            rng, [configuration_width(periodic), width, width, width, 1], zero_last=True
        )
        if self.settings.damping == "constant":
            damping: Any = {"raw": np.zeros(ph.m)}
        else:
            inputs = state_width(periodic, with_time=self.settings.damping == "tz")
            damping = mlp_init(rng, [inputs, width, width, ph.m], zero_last=True)
        scales = input_scales(ph, task)
        scales["energy"] = self.settings.energy_scale * scales["energy"]
        return {"potential": potential, "damping": damping, "scales": scales}

    def scalar_parameters(self) -> tuple[str, ...]:
        """The constant damping K is one parameter per channel: the scalar learning rate."""
        return ("damping",) if self.settings.damping == "constant" else ()

    def added_potential(self, q: Array, params: Any, ph: PortHamiltonian) -> Array:
        """V*(q), shape (B,), in J."""
        scales = params["scales"]
        features = configuration_features(ph.xp, q, periodic_flags(ph), scales["q"])
        phi = mlp_apply(ph.xp, params["potential"], features, POTENTIAL_ACTIVATIONS)[:, 0]
        return scales["energy"] * phi

    def potential_and_gradient(
        self, q: Array, params: Any, ph: PortHamiltonian
    ) -> tuple[Array, Array]:
        """V*(q) (B,) and dV*/dq (B, n), by forward tangents through the network."""
        xp = ph.xp
        periodic = periodic_flags(ph)
        n = len(periodic)
        scales = params["scales"]
        features = configuration_features(xp, q, periodic, scales["q"])
        # d features / d q_i, one (B, d) array per coordinate i (2-D matmuls only)
        tangents = []
        for i in range(n):
            columns = []
            for j, flag in enumerate(periodic):
                one = xp.ones_like(q[:, j]) if j == i else xp.zeros_like(q[:, j])
                if flag:
                    columns += [-xp.sin(q[:, j]) * one, xp.cos(q[:, j]) * one]
                else:
                    columns.append(one / scales["q"][j])
            tangents.append(xp.stack(columns, axis=-1))
        h, tangents = mlp_apply_with_tangents(
            xp, params["potential"], features, tangents, POTENTIAL_ACTIVATIONS
        )
        gradient = xp.stack([tangent[:, 0] for tangent in tangents], axis=-1)
        return scales["energy"] * h[:, 0], scales["energy"] * gradient

    def damping_gains(self, t: Array, z: Array, params: Any, ph: PortHamiltonian) -> Array:
        """The diagonal of K*(t, z) >= kappa, shape (B, m)."""
        xp = ph.xp
        if self.settings.damping == "constant":
            raw = params["damping"]["raw"] * xp.ones_like(z[:, :1])
        else:
            time = None
            if self.settings.damping == "tz":
                time = held_time(xp, t, z, self.settings.time_horizon)
            features = state_features(xp, time, z, periodic_flags(ph), params["scales"])
            raw = mlp_apply(xp, params["damping"], features, DAMPING_ACTIVATIONS)
        gains = softplus_with_slope_floor(xp, raw, ph.backend.stop_gradient, DAMPING_SLOPE_FLOOR)
        return self.settings.kappa + gains

    def injected_damping(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """K*(t, z) as matrices, (B, m, m)."""
        return diagonal_matrices(ph.xp, self.damping_gains(t, z, params, ph))

    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        return self._control_terms(t, z, params, ph)[0]

    def _control_terms(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian
    ) -> tuple[Array, Array, Array, Array]:
        """u (B, m), dV*/dq (B, n), dH/dp (B, n) and y = g^T dH/dp (B, m)."""
        xp = ph.xp
        q, p = ph.split(z)
        _, dvs_dq = self.potential_and_gradient(q, params, ph)
        mass_inv = ph.system.mass_inv(xp, q)
        dh_dp = 0.5 * ((mass_inv + xp.matrix_transpose(mass_inv)) @ p[:, :, None])[:, :, 0]
        g = ph.system.input_matrix(xp, q)
        output = (xp.matrix_transpose(g) @ dh_dp[:, :, None])[:, :, 0]
        # -G^+ F^T grad_z V* with grad_z V* = (dV*/dq, 0) is -(g^T g)^-1 g^T dV*/dq.
        shaping = -left_pseudo_inverse_apply(xp, g, dvs_dq)
        u = shaping - self.damping_gains(t, z, params, ph) * output
        return u, dvs_dq, dh_dp, output

    def desired_energy(self, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        """H_d = H + V*, shape (B,), in J."""
        q, _ = ph.split(z)
        return ph.hamiltonian(z) + self.added_potential(q, params, ph)

    def desired_energy_rate(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """dH_d/dt = u^T y - dH/dp^T D dH/dp + dV*/dq . dH/dp (power balance), shape (B,)."""
        xp = ph.xp
        u, dvs_dq, dh_dp, output = self._control_terms(t, z, params, ph)
        damping = ph.system.damping(xp, ph.split(z)[0])
        dissipation = xp.sum(dh_dp * (damping @ dh_dp[:, :, None])[:, :, 0], axis=-1)
        return xp.sum(u * output, axis=-1) - dissipation + xp.sum(dvs_dq * dh_dp, axis=-1)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [OptimalEnergyShaping]
