"""Controller plugins: registration, the reduced shaping term, passivity by construction
(Lemma 1) and cross-backend agreement of u and of the policy-cost gradient."""

from __future__ import annotations

import numpy as np
import pytest

from phbench import PortHamiltonian, default_registry
from phbench.control_helpers import left_pseudo_inverse_apply
from phbench.controller import Controller, ControllerSettings
from phbench.nn import flatten_tree, tree_leaves, tree_map
from phbench.policy.training import PolicyObjective, PolicySettings

CONTROLLERS = ("oes", "pd_plus", "eb_pbc", "neural")


def controller(name: str, **settings: object):  # type: ignore[no-untyped-def]
    return default_registry().info("controller", name).factory(ControllerSettings(**settings))


def bound(system: str, backend: str = "torch", **parameters: float) -> PortHamiltonian:
    registry = default_registry()
    return PortHamiltonian(registry.system(system, **parameters), registry.backend(backend))


def random_params(name: str, ph: PortHamiltonian, seed: int = 0, **settings: object):  # type: ignore[no-untyped-def]
    """Initial parameters plus noise, so the zero-initialised last layers are non-zero."""
    rng = np.random.default_rng(seed)
    params = controller(name, **settings).init_params(rng, ph, ph.system.task("swingup"))
    return tree_map(lambda leaf: leaf + 0.3 * rng.standard_normal(leaf.shape), params)


def random_states(ph: PortHamiltonian, count: int, seed: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    z = rng.uniform(-2 * np.pi, 2 * np.pi, size=(count, 2 * ph.n))
    t = rng.uniform(0.0, 5.0, size=(count, 1))
    return ph.backend.asarray(t), ph.backend.asarray(z)


def test_the_four_controllers_are_registered() -> None:
    assert set(CONTROLLERS) <= set(default_registry().names("controller"))


@pytest.mark.parametrize("columns", [1, 2])
def test_left_pseudo_inverse_apply_is_the_least_squares_solution(columns: int) -> None:
    """A^+ x for a batch of full-column-rank A (3 x c): numpy's pseudo-inverse, one column
    (the division) and two (the solve) alike."""
    rng = np.random.default_rng(0)
    matrix, vector = rng.normal(size=(5, 3, columns)), rng.normal(size=(5, 3))
    expected = np.einsum("bcr,br->bc", np.linalg.pinv(matrix), vector)
    np.testing.assert_allclose(left_pseudo_inverse_apply(np, matrix, vector), expected, rtol=1e-12)


def test_oes_shaping_term_reduces_to_the_input_channel_form() -> None:
    """u = -G^+ F^T grad_z V* - K* g^T dH/dp (grad V* and grad H by autodiff) equals the
    controller's u (forward tangents, -(g^T g)^-1 g^T dV*/dq), on a plant with g = 1.7."""
    ph = bound("torsional")
    ph_gain = PortHamiltonian(_ScaledInput(ph.system, 1.7), ph.backend)
    oes = controller("oes")
    params = ph.backend.parameters(random_params("oes", ph_gain))
    t, z = random_states(ph_gain, 50, seed=1)
    task = ph.system.task("swingup")
    u = oes.control(t, z, params, ph_gain, task)
    q = z[:, :1]
    dvs = ph.backend.grad(lambda x: oes.added_potential(x, params, ph_gain), q)
    grad_vs = ph.xp.concat([dvs, ph.xp.zeros_like(dvs)], axis=-1)
    f_t_grad = (ph.xp.matrix_transpose(ph_gain.system_matrix(q)) @ grad_vs[:, :, None])[:, :, 0]
    shaping = -left_pseudo_inverse_apply(ph.xp, ph_gain.full_input_matrix(q), f_t_grad)
    expected = shaping - oes.damping_gains(t, z, params, ph_gain) * ph_gain.passive_output(z)
    np.testing.assert_allclose(ph.backend.to_numpy(u), ph.backend.to_numpy(expected), atol=1e-12)
    reduced = -dvs / 1.7 - oes.damping_gains(t, z, params, ph_gain) * ph_gain.passive_output(z)
    np.testing.assert_allclose(ph.backend.to_numpy(u), ph.backend.to_numpy(reduced), atol=1e-12)


@pytest.mark.parametrize("system", ["torsional", "two_link"])
def test_oes_fast_terms_equal_autodiff(system: str) -> None:
    """The forward-tangent dV*/dq and the power-balance dH_d/dt equal the autodiff ones."""
    ph = bound(system)
    oes = controller("oes")
    task = ph.system.task("swingup")
    params = ph.backend.parameters(random_params("oes", ph))
    t, z = random_states(ph, 200, seed=7)
    q = z[:, : ph.n]
    value, gradient = oes.potential_and_gradient(q, params, ph)
    autodiff = ph.backend.grad(lambda x: oes.added_potential(x, params, ph), q)
    to_numpy = ph.backend.to_numpy
    np.testing.assert_allclose(to_numpy(value), to_numpy(oes.added_potential(q, params, ph)))
    np.testing.assert_allclose(to_numpy(gradient), to_numpy(autodiff), rtol=1e-10, atol=1e-12)
    rate = oes.desired_energy_rate(t, z, params, ph, task)
    generic = Controller.desired_energy_rate(oes, t, z, params, ph, task)
    np.testing.assert_allclose(to_numpy(rate), to_numpy(generic), rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("system", ["torsional", "two_link"])
@pytest.mark.parametrize("damping", ["tz", "z", "constant"])
def test_oes_is_passive_by_construction(system: str, damping: str) -> None:
    """Lemma 1: dH_d/dt = -dH/dp^T (D + g K* g^T) dH/dp <= 0, K* >= kappa, 10,000 states."""
    ph = bound(system)
    oes = controller("oes", damping=damping)
    task = ph.system.task("swingup")
    params = ph.backend.parameters(random_params("oes", ph, damping=damping))
    t, z = random_states(ph, 10_000, seed=2)
    to_numpy = ph.backend.to_numpy
    rate = to_numpy(oes.desired_energy_rate(t, z, params, ph, task))
    gains = to_numpy(oes.damping_gains(t, z, params, ph))
    q = z[:, : ph.n]
    velocity = to_numpy(ph.velocity(z))
    g = to_numpy(ph.system.input_matrix(ph.xp, q))
    damping_matrix = to_numpy(ph.system.damping(ph.xp, q))
    total = damping_matrix + np.einsum("bik,bk,bjk->bij", g, gains, g)
    expected = -np.einsum("bi,bij,bj->b", velocity, total, velocity)
    assert rate.max() <= 1e-9
    np.testing.assert_allclose(rate, expected, rtol=1e-9, atol=1e-9)
    assert gains.min() >= oes.settings.kappa
    if damping != "constant":
        assert np.ptp(gains) > 0  # the random network really varies K*


@pytest.mark.parametrize("name", ["pd_plus", "eb_pbc"])
def test_gain_controllers_are_passive_on_the_exact_plant(name: str) -> None:
    ph = bound("two_link")
    law = controller(name)
    params = ph.backend.parameters(random_params(name, ph))
    t, z = random_states(ph, 2_000, seed=3)
    task = ph.system.task("swingup")
    rate = ph.backend.to_numpy(law.desired_energy_rate(t, z, params, ph, task))
    assert rate.max() <= 1e-9
    generic = ph.backend.to_numpy(Controller.desired_energy_rate(law, t, z, params, ph, task))
    np.testing.assert_allclose(rate, generic, rtol=1e-9, atol=1e-10)  # the power-balance form


def test_pd_plus_cancels_the_potential_with_the_derived_signs() -> None:
    """pdot = -Kp (q - q*) - (Kd + D) qdot under pd_plus (not the paper's printed signs)."""
    ph = bound("torsional")
    params = ph.backend.parameters(random_params("pd_plus", ph))
    t, z = random_states(ph, 20, seed=4)
    task = ph.system.task("swingup")
    u = controller("pd_plus").control(t, z, params, ph, task)
    pdot = ph.backend.to_numpy(ph.dynamics(z, u))[:, 1]
    kp, kd = (float(np.exp(ph.backend.to_numpy(params[key]))[0]) for key in ("log_kp", "log_kd"))
    q, p = ph.backend.to_numpy(z).T
    np.testing.assert_allclose(pdot, -kp * (q - np.pi) - (kd + 0.01) * p, atol=1e-12)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_torch_and_jax_agree_on_u_and_on_the_cost_gradient(name: str) -> None:
    """Two rk4 steps of a batch of 2 with width-4 networks (JAX compiles the gradient of a
    diffrax rollout: kept tiny); u on 16 states."""
    values = {}
    for backend in ("torch", "jax"):
        ph = bound("two_link", backend)
        task = ph.system.task("swingup")
        law = controller(name, hidden=4)
        params = ph.backend.parameters(random_params(name, ph, seed=5, hidden=4))
        t, z = random_states(ph, 16, seed=6)
        u = ph.backend.to_numpy(law.control(t[0, 0], z, params, ph, task))
        settings = PolicySettings(horizon=0.04, batch=2, iters=1)
        objective = PolicyObjective(law, ph, task, settings)
        values[backend] = (u, _loss_gradient(backend, objective, params))
    np.testing.assert_allclose(values["torch"][0], values["jax"][0], rtol=1e-8, atol=1e-10)
    torch_gradient, jax_gradient = values["torch"][1], values["jax"][1]
    assert torch_gradient.keys() == jax_gradient.keys()
    for key, value in torch_gradient.items():
        np.testing.assert_allclose(value, jax_gradient[key], rtol=1e-8, atol=1e-10, err_msg=key)


def _loss_gradient(backend: str, objective: PolicyObjective, params):  # type: ignore[no-untyped-def]
    """d L_u / d params as {path: array} (paths as in params.npz)."""
    z0 = objective.initial_states(0)
    if backend == "torch":
        import torch

        loss = objective.loss(params, z0)
        leaves = tree_leaves(params)
        grads = torch.autograd.grad(loss, leaves, allow_unused=True)  # V*'s last bias: unused
        arrays = [
            np.zeros(leaf.shape) if g is None else g.detach().numpy()
            for g, leaf in zip(grads, leaves, strict=True)
        ]
        paths = flatten_tree(objective.ph.backend.parameters_to_numpy(params))
        return dict(zip(paths, arrays, strict=True))
    import jax

    gradient = jax.jit(jax.grad(objective.loss))(params, z0)
    return flatten_tree(gradient)


class _ScaledInput:
    """The torsional plant with g = gain (a non-identity input matrix)."""

    def __init__(self, system, gain: float) -> None:  # type: ignore[no-untyped-def]
        self._system, self._gain = system, gain
        self.n, self.m, self.periodic = system.n, system.m, system.periodic
        self.task = system.task

    def mass_inv(self, xp, q):  # type: ignore[no-untyped-def]
        return self._system.mass_inv(xp, q)

    def potential(self, xp, q):  # type: ignore[no-untyped-def]
        return self._system.potential(xp, q)

    def input_matrix(self, xp, q):  # type: ignore[no-untyped-def]
        return self._gain * self._system.input_matrix(xp, q)

    def damping(self, xp, q):  # type: ignore[no-untyped-def]
        return self._system.damping(xp, q)
