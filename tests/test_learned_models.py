"""Model plugins through the registry: HNN and NeuralODE (and NeuralPH lightly).

Seeds, the HNN's power balance, energy conservation and anchor, settings errors, program
keys, and a tiny fit on step-excitation data of the planar pendulum. The shapes and
finiteness of every built-in model's bound functions and their torch/jax parity in float64
are the contract kit's ``model_dynamics``, ``model_structure`` and ``model_parity`` cases
of this suite's matrix (tests/conftest.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from phbench import (
    LearnedModel,
    PhbenchError,
    PortHamiltonian,
    bind,
    default_registry,
    flatten_tree,
    tree_map,
)
from phbench.models.data import step_excitation
from phbench.models.training import TrainSettings, fit

SYSTEMS = ("planar", "torsional", "two_link")
BACKENDS = ("torch", "jax")
MODELS = ("hnn", "neural_ode", "neural_ph")
HIDDEN = (16, 16)
BATCH = 8


@pytest.fixture(scope="module")
def registry():  # type: ignore[no-untyped-def]
    return default_registry()


@pytest.fixture(scope="module")
def backends(registry):  # type: ignore[no-untyped-def]
    return {name: registry.backend(name, dtype="float64") for name in BACKENDS}


def make_model(registry, name: str, system_name: str, seed: int = 0) -> LearnedModel:  # type: ignore[no-untyped-def]
    cls = registry.model(name)
    return cls.create(registry.system(system_name), cls.make_settings(HIDDEN), seed)


def on_backend(model: LearnedModel, backend: Any) -> Any:
    """The model bound to ``backend``, its numpy parameters converted."""
    return bind(model.with_params(tree_map(backend.asarray, model.params)), backend)


def random_last_layer(model: LearnedModel, seed: int) -> LearnedModel:
    """A NeuralODE with a random (not zero) last layer, so that f is not identically 0."""
    rng = np.random.default_rng(seed)
    layers = [dict(layer) for layer in model.params["vector_field"]]
    layers[-1] = {key: rng.normal(size=value.shape) for key, value in layers[-1].items()}
    return model.with_params({"vector_field": layers})


def inputs(n: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.0, 2.0, size=(BATCH, 2 * n)), rng.uniform(-2.0, 2.0, size=(BATCH, m))


@pytest.mark.parametrize("name", MODELS)
def test_seed_fixes_the_parameters(registry, name) -> None:  # type: ignore[no-untyped-def]
    system = registry.system("two_link")
    cls = registry.model(name)
    settings = cls.make_settings(HIDDEN)
    first, again, other = (
        flatten_tree(cls.init_params(system, settings, seed)) for seed in (7, 7, 8)
    )
    assert sorted(first) == sorted(again) == sorted(other)
    for path, leaf in first.items():
        assert isinstance(leaf, np.ndarray)
        np.testing.assert_array_equal(leaf, again[path], err_msg=path)
    assert any(not np.array_equal(leaf, other[path]) for path, leaf in first.items())


@pytest.mark.parametrize("backend_name", BACKENDS)
@pytest.mark.parametrize("system_name", SYSTEMS)
def test_hnn_power_balance_has_no_dissipation(  # type: ignore[no-untyped-def]
    registry, backends, system_name, backend_name
) -> None:
    """dH/dt = grad H . f = u^T y exactly: J is skew and D = 0."""
    model = make_model(registry, "hnn", system_name, seed=2)
    backend = backends[backend_name]
    bound = on_backend(model, backend)
    z, u = (backend.asarray(a) for a in inputs(model.n, model.m, seed=6))
    rate = backend.to_numpy(bound.hamiltonian_rate(z, u))
    supplied = backend.to_numpy(backend.xp.sum(u * bound.passive_output(z), axis=-1))
    np.testing.assert_allclose(rate, supplied, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(backend.to_numpy(bound.natural_dissipation(z)), 0.0)
    assert np.abs(supplied).max() > 1e-3  # the check is not 0 = 0


@pytest.mark.parametrize("backend_name", BACKENDS)
@pytest.mark.parametrize("system_name", ["planar", "two_link"])
def test_unforced_hnn_conserves_its_energy(  # type: ignore[no-untyped-def]
    registry, backends, system_name, backend_name
) -> None:
    """u = 0: H_theta is constant along rk4 rollouts, to the solver's accuracy."""
    model = make_model(registry, "hnn", system_name, seed=4)
    backend = backends[backend_name]
    bound = on_backend(model, backend)
    n, m = model.n, model.m
    z0 = backend.asarray(np.random.default_rng(5).uniform(-2.0, 2.0, size=(BATCH, 2 * n)))
    u = backend.asarray(np.zeros((BATCH, m)))
    ts = np.arange(101) * 0.01
    with backend.no_graph():
        traj = backend.odeint(lambda t, z, a: bound.dynamics(z, a), z0, ts, args=u)
        energy = backend.to_numpy(bound.hamiltonian(traj.reshape(-1, 2 * n)))
    energy = energy.reshape(len(ts), BATCH)
    moved = np.abs(backend.to_numpy(traj[-1] - traj[0])).max()
    drift = np.abs(energy - energy[0]) / np.maximum(np.abs(energy[0]), 1e-3)
    assert moved > 1e-2  # the state does move
    assert drift.max() < 1e-6


def test_hnn_is_anchored_at_the_true_potential(registry) -> None:  # type: ignore[no-untyped-def]
    """H(0, 0) = V_true(0), here for a plant whose V(0) is not 0."""
    planar = registry.system("planar")

    class Lifted(type(planar)):  # type: ignore[misc]
        def potential(self, xp: Any, q: Any) -> Any:
            return super().potential(xp, q) + 1.5

    for system in (planar, registry.system("two_link"), Lifted()):
        cls = registry.model("hnn")
        model = cls.create(system, cls.make_settings(HIDDEN), seed=9)
        zero = np.zeros((1, 2 * system.n))
        expected = system.potential(np, zero[:, : system.n])[0]
        assert model.hamiltonian(np, zero)[0] == pytest.approx(expected, abs=1e-12)
        assert model.hamiltonian(np, zero + 0.5)[0] != pytest.approx(expected)


def test_hnn_is_periodic_in_periodic_coordinates(registry) -> None:  # type: ignore[no-untyped-def]
    model = make_model(registry, "hnn", "planar", seed=1)
    z, _ = inputs(1, 1, seed=2)
    shifted = z + np.array([2 * np.pi, 0.0])
    np.testing.assert_allclose(model.hamiltonian(np, z), model.hamiltonian(np, shifted), atol=1e-12)
    np.testing.assert_allclose(
        model.input_matrix(np, z[:, :1]), model.input_matrix(np, shifted[:, :1]), atol=1e-12
    )


def test_neural_ode_starts_at_rest(registry) -> None:  # type: ignore[no-untyped-def]
    model = make_model(registry, "neural_ode", "two_link", seed=0)
    z, u = inputs(2, 2, seed=3)
    np.testing.assert_array_equal(model.vector_field(np, z, u), 0.0)
    first = model.params["vector_field"][0]["w"]
    assert first.shape == (2 * 3 + 2 + 2, HIDDEN[0]) and np.abs(first).max() > 0


@pytest.mark.parametrize("name", ["hnn", "neural_ode"])
def test_settings_and_parameters_are_checked(registry, name) -> None:  # type: ignore[no-untyped-def]
    cls = registry.model(name)
    with pytest.raises(PhbenchError, match=r"^'foo': not a setting of model"):
        cls.make_settings(foo=1)
    with pytest.raises(PhbenchError, match="hidden"):
        cls.make_settings((0,))
    with pytest.raises(PhbenchError, match="activation"):
        cls.make_settings(activation="sigmoid")
    with pytest.raises(PhbenchError, match="coordinate_scale"):
        cls.make_settings(coordinate_scale=0.0)
    settings = cls.make_settings([8, 8], coordinate_scale=1.0)
    assert settings.hidden == (8, 8) and settings.coordinate_scale == 1.0
    system = registry.system("planar")
    params = cls.init_params(system, settings, seed=0)
    with pytest.raises(PhbenchError, match="lack the component"):
        cls(system, settings, dict(list(params.items())[1:]))


@pytest.mark.parametrize("name", MODELS)
def test_program_key_ignores_the_weights(registry, name) -> None:  # type: ignore[no-untyped-def]
    one = make_model(registry, name, "torsional", seed=0)
    other = make_model(registry, name, "torsional", seed=1)
    assert one.program_key() == other.program_key()
    assert hash(one.program_key()) == hash(other.program_key())
    wider = registry.model(name).create(
        registry.system("torsional"), registry.model(name).make_settings((8,)), 0
    )
    assert wider.program_key() != one.program_key()
    assert make_model(registry, name, "planar").program_key() != one.program_key()


@pytest.mark.parametrize("name", ["hnn", "neural_ode"])  # NeuralPH: tests/test_model_training.py
def test_tiny_fit_lowers_the_validation_loss(registry, backends, name) -> None:  # type: ignore[no-untyped-def]
    system = registry.system("planar")
    backend = backends["torch"]
    plant = PortHamiltonian(system, backend)
    data = step_excitation(plant, system.task("swingup"), 8, seed=0)  # 40 trajectories
    model = make_model(registry, name, "planar", seed=0)
    # 8 steps an epoch; lr 3e-2 so that 3 epochs move the validation loss clearly (at 3e-3
    # the hnn's first epochs trade validation for training loss on so few trajectories)
    result = fit(model, data, backend, TrainSettings(epochs=3, batch_size=64, lr=3e-2))
    assert result.status == "completed", result.message
    val = result.history["val_loss"].to_numpy()
    assert np.isfinite(val).all() and val[-1] < val[0]
    assert np.isfinite(result.best_val_loss)
    assert all(np.isfinite(leaf).all() for leaf in flatten_tree(result.params).values())
