"""The skeleton of a model plugin: a small learned port-Hamiltonian model, to edit.

``MODULE`` is the model ``phbench_NAME.py`` (M^-1, V, g from networks of the coordinates,
a trained constant D; structured so it is passive for any parameters), ``TEST`` a test of
that structure (unforced, it only dissipates; V is anchored to the plant's V(0)),
``SWEEP`` a fit sweep of it next to the built-in ``neural_ph``; placeholders ``$name``,
``$cls`` (see ``phbench.cli.templates``).
"""

from __future__ import annotations

from string import Template

MODULE = Template('''\
"""$name: a phbench model plugin. Edit the model; keep the interface.

A learned port-Hamiltonian model of any plant with n coordinates and m inputs:

    M^-1(q) = L(q)^T L(q) + eps I,   L(q) = reshape(l(phi(q)), (n, n))
    V(q)    = v(phi(q)) - v(phi(0)) + V_true(0)
    g(q)    = reshape(b(phi(q)), (n, m))
    D       = diag(softplus(d))

with l, v, b MLPs of the coordinate features phi(q) (``phbench.coordinate_features``:
(cos q_i, sin q_i) for a periodic angle, q_i / scale else) and d (n,) trained. M^-1 is
symmetric positive definite and D positive semidefinite for any parameters, so with its
structure ``port_hamiltonian`` (the four functions of a ``phbench.System``) ``phbench.bind``
derives H = 1/2 p^T M^-1 p + V, f = F grad H + G u and dH/dt = u^T y - d <= u^T y. The
anchor fixes the constant that the dynamics cannot see to the plant's V(0).

Each function receives the backend's array namespace xp and a batch q (B, n) and returns
arrays batched over B: M^-1 (B, n, n), V (B,), g (B, n, m), D (B, n, n). Parameters are a
dict of numpy arrays from ``init_params`` (the same numbers on every backend for a seed);
``self.params`` holds backend arrays once the model is bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from phbench import (
    LearnedModel,
    NetworkSettings,
    PhbenchError,
    System,
    coordinate_feature_count,
    coordinate_features,
    diagonal_matrix,
    hookimpl,
    mlp_apply,
    mlp_init,
    softplus,
)


@dataclass(frozen=True)  # frozen and hashable: compiled programs are keyed by the settings
class ${cls}Settings(NetworkSettings):
    """The architecture: ``hidden`` (the widths of the l, v and b networks), ``activation``
    and ``coordinate_scale`` from ``NetworkSettings``, and the model's own. Every field has
    a default; a config sets them with ``model_options:`` (``hidden`` also by ``hidden:``)."""

    eps: float = 1e-3  # M^-1 >= eps I
    initial_damping: float = 0.1  # the diagonal of D at initialisation

    def __post_init__(self) -> None:  # a bad setting is a one-line PhbenchError
        super().__post_init__()
        for key in ("eps", "initial_damping"):
            if not getattr(self, key) > 0:
                raise PhbenchError(f"{key} must be positive, got {getattr(self, key)!r}")


class $cls(LearnedModel):
    name = "$name"
    structure = "port_hamiltonian"  # what it carries: M^-1, V, g and D (phbench.STRUCTURES)
    Settings = ${cls}Settings
    components = ("mass_inv", "potential", "input_matrix", "damping")  # keys of every tree

    def __init__(self, system: System, settings: ${cls}Settings, params: dict[str, Any]) -> None:
        super().__init__(system, settings, params)  # n, m, periodic, angles from the plant
        self.potential_at_zero = float(system.potential(np, np.zeros((1, system.n)))[0])
        self._activations = settings.activations()  # hidden ones, then linear

    @classmethod
    def init_params(cls, system: System, settings: ${cls}Settings, seed: int) -> dict[str, Any]:
        rng = np.random.default_rng(seed)  # draw everything from it: a seed fixes the model
        n, m = system.n, system.m
        k = coordinate_feature_count(system.periodic, system.angles)
        return {
            "mass_inv": mlp_init(rng, (k, *settings.hidden, n * n)),
            "potential": mlp_init(rng, (k, *settings.hidden, 1)),
            "input_matrix": mlp_init(rng, (k, *settings.hidden, n * m)),
            "damping": np.full(n, math.log(math.expm1(settings.initial_damping))),
        }

    def _net(self, xp: Any, name: str, q: Any) -> Any:
        features = coordinate_features(
            xp, q, self.periodic, self.angles, self.settings.coordinate_scale
        )
        return mlp_apply(xp, self.params[name], features, self._activations)

    def mass_inv(self, xp: Any, q: Any) -> Any:
        factor = xp.reshape(self._net(xp, "mass_inv", q), (q.shape[0], self.n, self.n))
        eye = diagonal_matrix(xp, q, [1.0] * self.n)
        return xp.matrix_transpose(factor) @ factor + self.settings.eps * eye

    def potential(self, xp: Any, q: Any) -> Any:
        zero = self._net(xp, "potential", xp.zeros_like(q[:1]))[0, 0]
        return self._net(xp, "potential", q)[:, 0] - zero + self.potential_at_zero

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return xp.reshape(self._net(xp, "input_matrix", q), (q.shape[0], self.n, self.m))

    def damping(self, xp: Any, q: Any) -> Any:
        eye = diagonal_matrix(xp, q, [1.0] * self.n)
        return eye * softplus(xp, self.params["damping"])[None, None, :]


@hookimpl
def phbench_models() -> list[type[LearnedModel]]:
    return [$cls]
''')

TEST = Template('''\
"""The model's own structure, beside the contract kit's generic checks."""

import numpy as np
from phbench import bind, default_registry, tree_map
from phbench_$name import $cls


def test_unforced_it_only_dissipates_and_v_is_anchored() -> None:
    """With u = 0, dH/dt = -dH/dp^T D dH/dp < 0 for any state; V(0) is the plant's V(0)."""
    registry = default_registry()
    system = registry.system("two_link")
    backend = registry.reference_backend()
    model = $cls.create(system, $cls.make_settings(hidden=(16,)), seed=0)
    ph = bind(model.with_params(tree_map(backend.asarray, model.params)), backend)
    z = backend.asarray(np.random.default_rng(1).uniform(-2.0, 2.0, (32, 2 * ph.n)))
    rate = backend.to_numpy(ph.hamiltonian_rate(z, backend.asarray(np.zeros((32, ph.m)))))
    dissipated = backend.to_numpy(ph.natural_dissipation(z))
    assert np.all(dissipated > 0)
    np.testing.assert_allclose(rate, -dissipated, rtol=1e-9, atol=1e-12)
    zero = np.zeros((1, ph.n))
    anchored = backend.to_numpy(ph.system.potential(ph.xp, backend.asarray(zero)))
    np.testing.assert_allclose(anchored, system.potential(np, zero), atol=1e-12)
''')

SWEEP = Template("""\
# $name next to the built-in neural_ph, fitted to step-excited data of the torsional
# pendulum and scored against it: 2 models x 2 seeds = 4 short fits (a few minutes on torch).
#   phbench sweep sweep.yaml --workers 1 && phbench report results/$name-sweep
# For a study: more trajectories, epochs and eval_states (see docs/sweep.md, kind fit).
name: $name-sweep
experiment: {kind: fit}
base:
  system: {name: torsional}
  task: swingup
  backend: {name: torch, dtype: float64}
  options:
    model: $name
    model_options: {hidden: [32, 32]}   # the widths of every network, of either model
    trajectories: 8       # initial states of the step data (each under 5 step inputs)
    epochs: 3             # passes over the training data
    batch_size: 8
    eval_states: 8        # test rollouts against the plant
    eval_horizon: 0.5     # s
sweep:
  grid:
    base.options.model: [$name, neural_ph]
  seeds: [0, 1]
""")
