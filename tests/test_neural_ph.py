"""NeuralPH: structure by construction, cross-backend agreement, anchoring, file round trip."""

from __future__ import annotations

import numpy as np
import pytest
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

from phbench import PhbenchError, PortHamiltonian, default_registry
from phbench.learned_model import ModelChoice
from phbench.models import load_model, save_model
from phbench.models.data import Dataset
from phbench.models.training import TrainSettings, per_example_loss
from phbench.nn import flatten_tree, tree_leaves, tree_map

SMALL = NeuralPHSettings(
    mass_hidden=(16, 16), potential_hidden=(16,), input_hidden=(16,), damping_hidden=(8,)
)


@pytest.fixture(scope="module")
def registry():  # type: ignore[no-untyped-def]
    return default_registry()


@pytest.mark.parametrize("system_name", ["torsional", "planar", "two_link"])
@pytest.mark.parametrize("damping", ["constant", "state"])
def test_structure_holds_for_random_untrained_params(registry, system_name, damping) -> None:  # type: ignore[no-untyped-def]
    """M^-1 SPD (eigenvalues >= eps) and D symmetric PSD at 10,000 random states."""
    system = registry.system(system_name)
    settings = NeuralPHSettings(
        mass_hidden=(16, 16), potential_hidden=(8,), input_hidden=(8,), damping=damping
    )
    model = NeuralPH(system, settings, init_params(system, settings, seed=3))
    q = np.random.default_rng(0).uniform(-10.0, 10.0, size=(10_000, system.n))
    mass_inv, damping_matrix = model.mass_inv(np, q), model.damping(np, q)
    assert mass_inv.shape == damping_matrix.shape == (10_000, system.n, system.n)
    for matrix in (mass_inv, damping_matrix):
        np.testing.assert_allclose(matrix, np.swapaxes(matrix, 1, 2), atol=1e-12)
    assert np.linalg.eigvalsh(mass_inv).min() >= settings.eps * (1 - 1e-9)
    assert np.linalg.eigvalsh(damping_matrix).min() >= -1e-12
    assert model.input_matrix(np, q).shape == (10_000, system.n, system.m)


def test_periodic_coordinates_make_the_model_periodic(registry) -> None:  # type: ignore[no-untyped-def]
    system = registry.system("planar")
    model = NeuralPH(system, SMALL, init_params(system, SMALL, seed=1))
    q = np.linspace(-3.0, 3.0, 7)[:, None]
    for name in ("mass_inv", "potential", "input_matrix"):
        fn = getattr(model, name)
        np.testing.assert_allclose(fn(np, q), fn(np, q + 2 * np.pi), atol=1e-12)


def test_potential_is_anchored_at_zero(registry) -> None:  # type: ignore[no-untyped-def]
    system = registry.system("two_link")
    model = NeuralPH(system, SMALL, init_params(system, SMALL, seed=2))
    zero = np.zeros((1, 2))
    assert model.potential(np, zero)[0] == pytest.approx(system.potential(np, zero)[0], abs=1e-12)


def test_known_components_come_from_the_truth(registry) -> None:  # type: ignore[no-untyped-def]
    system = registry.system("two_link")
    settings = NeuralPHSettings(mass_hidden=(8,), known=("mass_inv", "damping"))
    params = init_params(system, settings, seed=0)
    assert set(params) == {"potential", "input_matrix", "spring"}
    model = NeuralPH(system, settings, params)
    q = np.random.default_rng(1).normal(size=(5, 2))
    np.testing.assert_allclose(model.mass_inv(np, q), system.mass_inv(np, q))
    np.testing.assert_allclose(model.damping(np, q), system.damping(np, q))


def test_unknown_settings_are_user_errors() -> None:
    with pytest.raises(PhbenchError, match="'inertia'"):
        NeuralPHSettings(known=("inertia",))
    with pytest.raises(PhbenchError, match="'viscous'"):
        NeuralPHSettings(damping="viscous")


def test_unforced_model_without_damping_conserves_its_energy(registry) -> None:  # type: ignore[no-untyped-def]
    """D = 0, u = 0: H_theta is conserved along rk4 rollouts (to the solver's accuracy)."""
    system = registry.system("two_link")
    backend = registry.backend("torch", dtype="float64")
    settings = NeuralPHSettings(
        mass_hidden=(16, 16), potential_hidden=(16,), input_hidden=(8,), damping="none"
    )
    params = tree_map(backend.asarray, init_params(system, settings, seed=4))
    ph = PortHamiltonian(NeuralPH(system, settings, params), backend)
    z0 = backend.asarray(np.random.default_rng(5).uniform(-2, 2, size=(32, 4)))
    u = backend.asarray(np.zeros((32, 2)))
    ts = np.arange(201) * 0.005
    traj = backend.odeint(lambda t, z, a: ph.dynamics(z, a), z0, ts, args=u)
    energy = backend.to_numpy(ph.hamiltonian(traj.reshape(-1, 4))).reshape(len(ts), 32)
    drift = np.abs(energy - energy[0]) / np.maximum(np.abs(energy[0]), 1e-3)
    assert drift.max() < 1e-6


def _loss_and_grads(backend, model, data, settings):  # type: ignore[no-untyped-def]
    loss_fn = per_example_loss(model, backend, settings, data.dt, data.observation)
    params = backend.parameters(model.params)
    batch = (
        (data.z.reshape(-1, 2), data.zdot.reshape(-1, 2), data.u.reshape(-1, 1))
        if settings.loss == "derivative"
        else (data.z[:, :3], data.u[:, :2])
    )
    arrays = [backend.asarray(a) for a in batch]
    if backend.name == "jax":
        import jax

        value, grads = jax.jit(jax.value_and_grad(lambda p: loss_fn(p, *arrays).mean()))(params)
    else:
        value = loss_fn(params, *arrays).mean()
        value.backward()
        # torch leaves the gradient of a parameter the loss does not reach (the last bias
        # of V: the anchor cancels it) as None; jax gives zeros.
        grads = tree_map(lambda leaf: leaf.grad if leaf.grad is not None else 0 * leaf, params)
        value = value.detach()
    return float(value), flatten_tree(tree_map(backend.to_numpy, grads))


@pytest.mark.parametrize("observation", ["momentum", "velocity"])
def test_same_loss_and_gradients_on_torch_and_jax(registry, observation) -> None:  # type: ignore[no-untyped-def]
    """Derivative-matching loss and its gradients, float64, from the same numpy params."""
    loss = "derivative"
    system = registry.system("torsional")
    model = NeuralPH(system, SMALL, init_params(system, SMALL, seed=7))
    rng = np.random.default_rng(8)
    data = Dataset(
        np.arange(5) * 0.01,
        rng.normal(size=(6, 5, 2)),
        rng.normal(size=(6, 5, 2)),
        rng.normal(size=(6, 5, 1)),
        observation,
    )
    settings = TrainSettings(loss=loss, rollout_steps=2)
    results = [
        _loss_and_grads(registry.backend(name, dtype="float64"), model, data, settings)
        for name in ("torch", "jax")
    ]
    (loss_torch, grads_torch), (loss_jax, grads_jax) = results
    assert loss_torch == pytest.approx(loss_jax, rel=1e-8, abs=1e-8)
    assert sorted(grads_torch) == sorted(grads_jax)
    for path, gradient in grads_torch.items():
        np.testing.assert_allclose(gradient, grads_jax[path], rtol=1e-8, atol=1e-8, err_msg=path)


def test_model_file_round_trip(registry, tmp_path) -> None:  # type: ignore[no-untyped-def]
    system = registry.system("two_link")
    settings = NeuralPHSettings(mass_hidden=(8, 8), damping="state", known=("input_matrix",))
    params = init_params(system, settings, seed=9)
    save_model(tmp_path / "model.npz", system.name, ModelChoice(NeuralPH, settings), params)
    name, choice, loaded = load_model(tmp_path / "model.npz")
    assert (name, choice) == (system.name, ModelChoice(NeuralPH, settings))
    for a, b in zip(tree_leaves(params), tree_leaves(loaded), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(PhbenchError, match=r"missing\.npz"):
        load_model(tmp_path / "missing.npz")


def test_spring_prior_continues_the_potential_quadratically(registry) -> None:  # type: ignore[no-untyped-def]
    """Non-periodic angles: networks of (cos q, sin q) only, plus 1/2 k q^2 with k > 0.

    So V(q + 2 pi) - V(q) is exactly the spring's 1/2 k ((q + 2 pi)^2 - q^2), the anchor
    still holds, and M^-1, g are 2 pi-periodic (the rigid-body structure of the plants).
    """
    system = registry.system("torsional")
    model = NeuralPH(system, SMALL, init_params(system, SMALL, seed=5))
    (k,) = model.stiffness()
    assert k == pytest.approx(SMALL.initial_stiffness)
    q = np.linspace(-9.0, 9.0, 13)[:, None]
    shifted = q + 2 * np.pi
    spring = 0.5 * k * (shifted[:, 0] ** 2 - q[:, 0] ** 2)
    np.testing.assert_allclose(
        model.potential(np, shifted) - model.potential(np, q), spring, atol=1e-9
    )
    for name in ("mass_inv", "input_matrix"):
        fn = getattr(model, name)
        np.testing.assert_allclose(fn(np, q), fn(np, shifted), atol=1e-12)
    zero = np.zeros((1, 1))
    assert model.potential(np, zero)[0] == pytest.approx(system.potential(np, zero)[0])
    # two-link: one stiffness per joint; the planar pendulum (periodic) gets none
    two_link = registry.system("two_link")
    assert set(init_params(two_link, SMALL, seed=0)["spring"]) == {"raw"}
    assert init_params(two_link, SMALL, seed=0)["spring"]["raw"].shape == (2,)
    assert "spring" not in init_params(registry.system("planar"), SMALL, seed=0)
    # without the prior, and with raw angle features, the old layout (q/pi, cos, sin)
    plain = NeuralPHSettings(mass_hidden=(8,), spring=False, raw_angles=True)
    params = init_params(system, plain, seed=0)
    assert "spring" not in params and params["potential"][0]["w"].shape[0] == 3
    assert NeuralPH(system, plain, params).stiffness().shape == (0,)
    no_spring = NeuralPHSettings(mass_hidden=(8,), spring=False)
    assert init_params(system, no_spring, seed=0)["potential"][0]["w"].shape[0] == 3


def test_spring_settings_are_checked() -> None:
    for field_name in ("coordinate_scale", "initial_stiffness", "scalar_gain"):
        with pytest.raises(PhbenchError, match=field_name):
            NeuralPHSettings(**{field_name: 0.0})


def test_model_file_without_spring_settings_loads_as_the_earlier_model(registry, tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json
    from dataclasses import asdict

    system = registry.system("torsional")
    legacy = NeuralPHSettings(
        mass_hidden=(8,),
        spring=False,
        raw_angles=True,
        coordinate_scale=1.0,
        scalar_gain=1.0,
        mass_factor="square",
    )
    params = init_params(system, legacy, seed=0)
    later = ("spring", "raw_angles", "coordinate_scale", "scalar_gain", "mass_factor")
    fields = {k: v for k, v in asdict(legacy).items() if k not in (*later, "initial_mass_inv")}
    arrays = flatten_tree(params) | {
        "__settings__": np.asarray(json.dumps(fields)),
        "__system__": np.asarray(system.name),
    }
    np.savez(tmp_path / "old.npz", **arrays)
    _, choice, loaded = load_model(tmp_path / "old.npz")
    settings = choice.settings
    assert choice == ModelChoice(NeuralPH, legacy)
    q = np.linspace(-7.0, 7.0, 5)[:, None]
    for function in ("potential", "mass_inv"):
        np.testing.assert_array_equal(
            getattr(NeuralPH(system, settings, loaded), function)(np, q),
            getattr(NeuralPH(system, legacy, params), function)(np, q),
        )
