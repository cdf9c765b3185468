"""Data collection, fitting and evaluation of NeuralPH models at tiny sizes (torch)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

from phbench import PhbenchError, PortHamiltonian, default_registry
from phbench.models import (
    TrainSettings,
    collect,
    fit,
    input_levels,
    load_dataset,
    save_dataset,
    step_excitation,
)
from phbench.models.evaluation import relative_errors, rollouts
from phbench.nn import tree_map
from phbench.simulate import sample_initial_states

SMALL = NeuralPHSettings(mass_hidden=(32, 32), potential_hidden=(32, 32), input_hidden=(16,))


@pytest.fixture(scope="module")
def setup():  # type: ignore[no-untyped-def]
    torch.set_num_threads(1)
    registry = default_registry()
    system = registry.system("torsional")
    backend = registry.backend("torch", dtype="float64")
    plant = PortHamiltonian(system, backend)
    data = step_excitation(plant, system.task("swingup"), 24, seed=0)
    return system, backend, plant, data


def test_step_excitation_schema(setup) -> None:  # type: ignore[no-untyped-def]
    _, backend, plant, data = setup
    assert data.t.shape == (16,) and data.dt == pytest.approx(0.01)
    assert data.z.shape == data.zdot.shape == (24 * 5, 16, 2)
    np.testing.assert_array_equal(data.u[:5, 0, 0], [-2, -1, 0, 1, 2])
    assert (data.u == data.u[:, :1]).all()
    # zdot is the plant's vector field at the recorded samples
    z = backend.asarray(data.z[:, 7])
    rate = backend.to_numpy(plant.dynamics(z, backend.asarray(data.u[:, 7])))
    np.testing.assert_allclose(data.zdot[:, 7], rate, atol=1e-12)
    assert input_levels(2).shape == (25, 2)


def test_policy_data_and_velocity_observation(setup, tmp_path) -> None:  # type: ignore[no-untyped-def]
    system, _, plant, _ = setup
    z0 = sample_initial_states(plant, system.task("regulation"), 3, seed=1)
    data = collect(
        plant, lambda t, z: -z[:, 1:2], z0, 0.05, 0.01, observation="velocity", noise_std=0.0
    )
    np.testing.assert_allclose(data.u[:, :, 0], -data.z[:, :, 1], atol=1e-12)  # p = qdot, J = 1
    np.testing.assert_allclose(data.zdot[:, :, 0], data.z[:, :, 1], atol=1e-12)
    save_dataset(tmp_path / "data.npz", data)
    loaded = load_dataset(tmp_path / "data.npz")
    assert loaded.observation == "velocity"
    np.testing.assert_array_equal(loaded.zdot, data.zdot)


def test_small_fit_reduces_loss_and_rollout_error(setup) -> None:  # type: ignore[no-untyped-def]
    system, backend, plant, data = setup
    model = NeuralPH(system, SMALL, init_params(system, SMALL, seed=0))
    z0 = backend.to_numpy(sample_initial_states(plant, system.task("swingup"), 32, seed=99))

    def mean_err(params):  # type: ignore[no-untyped-def]
        learned = PortHamiltonian(model.with_params(tree_map(backend.asarray, params)), backend)
        _, z, z_hat = rollouts(plant, learned, z0, 0.5, 0.01, "momentum")
        return relative_errors(z, z_hat, system.periodic)[0][-1].mean()

    result = fit(model, data, backend, TrainSettings(epochs=40, batch_size=128, lr=3e-3))
    assert result.status in ("completed", "early_stopped"), result.message
    history = result.history
    assert result.best_val_loss < 0.2 * history["val_loss"].iloc[0]
    assert history["train_loss"].iloc[-1] < 0.2 * history["train_loss"].iloc[0]
    assert mean_err(result.params) < 0.5 * mean_err(model.params)


def test_huge_learning_rate_ends_as_diverged(setup) -> None:  # type: ignore[no-untyped-def]
    system, backend, _, data = setup
    model = NeuralPH(system, SMALL, init_params(system, SMALL, seed=0))
    result = fit(model, data, backend, TrainSettings(epochs=30, batch_size=64, lr=10.0))
    assert result.status == "diverged"
    assert "diverged" in result.message and "lr 10" in result.message
    assert all(np.isfinite(leaf).all() for leaf in _leaves(result.params))


def test_rollout_loss_fit_runs(setup) -> None:  # type: ignore[no-untyped-def]
    system, backend, _, data = setup
    tiny = NeuralPHSettings(mass_hidden=(8,), potential_hidden=(8,), input_hidden=(8,))
    model = NeuralPH(system, tiny, init_params(system, tiny, seed=0))
    settings = TrainSettings(loss="rollout", rollout_steps=3, epochs=2, batch_size=256)
    result = fit(model, data.subset(np.arange(20)), backend, settings)
    assert len(result.history) == 2 and np.isfinite(result.history["val_loss"]).all()


def test_bad_settings_are_user_errors() -> None:
    with pytest.raises(PhbenchError, match="'mse'"):
        TrainSettings(loss="mse")
    with pytest.raises(PhbenchError, match="-1"):
        TrainSettings(lr=-1.0)


def _leaves(tree):  # type: ignore[no-untyped-def]
    from phbench.nn import tree_leaves

    return tree_leaves(tree)
