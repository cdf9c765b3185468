"""NeuralPH's M^-1 factor (``mass_factor``): the Cholesky default starts well conditioned on
every seed, is symmetric positive definite (eigenvalues >= eps) for any parameters, has the
documented layout, and a model file written before the setting loads as the square factor
with the M^-1 it had. The contract kit's ``model_conditioning`` case runs on every model in
this suite's matrix (tests/conftest.py); here its failure message is checked too."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

from phbench import System, default_registry
from phbench.learned_model import ModelChoice
from phbench.models import load_model
from phbench.nn import flatten_tree, mlp_apply
from phbench.testing import ContractError
from phbench.testing.model_checks import check_mass_conditioning
from phbench.testing.sampling import perturbed

SMALL = NeuralPHSettings(
    mass_hidden=(16, 16), potential_hidden=(8,), input_hidden=(8,), damping_hidden=(8,)
)
#: the smallest eigenvalue of an initial M^-1 over the two-link task box, at least (the
#: plant's is 0.34; the Cholesky default gives c + eps = 1.001, the square factor eps)
FLOOR = 0.1


@pytest.fixture(scope="module")
def two_link() -> System:
    return default_registry().system("two_link")


def box_states(system: System, count: int = 256, seed: int = 0) -> np.ndarray:
    """q ~ U(q box of the task ``swingup``): (count, n)."""
    limits = system.task("swingup").q_limits()
    return np.random.default_rng(seed).uniform(*limits, size=(count, system.n))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_initial_mass_inverse_is_well_conditioned(two_link: System, seed: int) -> None:
    """The default (paper-sized) model at init: M^-1 = (c + eps) I at every q, c = 1, so its
    smallest eigenvalue over 256 q of the box is 1.001 (the square factor's is 1e-3)."""
    settings = NeuralPH.make_settings()
    assert settings.mass_factor == "cholesky"
    model = NeuralPH.create(two_link, settings, seed)
    mass_inv = model.mass_inv(np, box_states(two_link))
    assert np.linalg.eigvalsh(mass_inv).min() >= FLOOR
    expected = (settings.initial_mass_inv + settings.eps) * np.eye(2)
    np.testing.assert_allclose(mass_inv, np.broadcast_to(expected, mass_inv.shape), rtol=1e-12)


@pytest.mark.parametrize("scale", [0.3, 3.0, 30.0])
def test_cholesky_mass_inverse_is_spd_for_any_parameters(two_link: System, scale: float) -> None:
    """Every parameter + N(0, scale^2): L lower triangular with a diagonal >= 0 (softplus
    is positive but underflows to 0 below r ~ -37 in float64, as at scale 30), M^-1 = L L^T
    + eps I symmetric with eigenvalues >= eps (to rounding of its size)."""
    params = perturbed(init_params(two_link, SMALL, seed=4), 1, scale)
    model = NeuralPH(two_link, SMALL, params)
    q = np.random.default_rng(2).uniform(-10.0, 10.0, size=(4000, 2))
    factor, mass_inv = model.cholesky_factor(np, q), model.mass_inv(np, q)
    assert np.all(factor[:, 0, 1] == 0.0) and np.all(np.diagonal(factor, axis1=1, axis2=2) >= 0)
    np.testing.assert_allclose(
        mass_inv, factor @ np.swapaxes(factor, 1, 2) + SMALL.eps * np.eye(2), rtol=1e-12
    )
    size = np.abs(mass_inv).max(axis=(1, 2))
    assert np.all(np.abs(mass_inv - np.swapaxes(mass_inv, 1, 2)).max(axis=(1, 2)) <= 1e-14 * size)
    eigenvalues = np.linalg.eigvalsh(mass_inv)
    assert np.all(eigenvalues[:, 0] >= SMALL.eps - 1e-12 * size)
    assert eigenvalues[:, -1].max() > 1e3 * SMALL.eps  # large parameters do reach large M^-1


def test_cholesky_factor_layout(two_link: System) -> None:
    """Network outputs r = (r_0, r_1, r_2) for n = 2: L = [[softplus r_0, 0], [r_2,
    softplus r_1]] (the diagonal first, then the strict lower part row by row)."""
    params = init_params(two_link, SMALL, seed=0)
    last = params["mass_cholesky"][-1]
    raw = np.array([0.4, -1.2, 0.7])
    params["mass_cholesky"][-1] = {"w": np.zeros_like(last["w"]), "b": raw}
    model = NeuralPH(two_link, SMALL, params)
    softplus = np.log1p(np.exp(raw[:2]))
    factor = np.array([[softplus[0], 0.0], [raw[2], softplus[1]]])
    q = box_states(two_link, count=3)
    np.testing.assert_allclose(model.cholesky_factor(np, q), np.broadcast_to(factor, (3, 2, 2)))
    np.testing.assert_allclose(
        model.mass_inv(np, q)[0], factor @ factor.T + SMALL.eps * np.eye(2), rtol=1e-14
    )


def test_file_without_mass_factor_loads_as_the_square_factor(
    two_link: System, tmp_path: Path
) -> None:
    """A file written before ``mass_factor`` (no such key, nor ``initial_mass_inv``) holds
    M^-1 = L^T L + eps I with L the reshaped n^2 outputs: it loads so, to the same numbers."""
    square = NeuralPHSettings(mass_hidden=(8, 8), mass_factor="square")
    params = init_params(two_link, square, seed=3)
    old = {k: v for k, v in asdict(square).items() if k not in ("mass_factor", "initial_mass_inv")}
    arrays = flatten_tree(params) | {
        "__model__": np.asarray("neural_ph"),
        "__settings__": np.asarray(json.dumps(old)),
        "__system__": np.asarray(two_link.name),
    }
    np.savez(tmp_path / "old.npz", **arrays)
    _, choice, loaded = load_model(tmp_path / "old.npz")
    assert choice == ModelChoice(NeuralPH, square)
    model = NeuralPH(two_link, choice.settings, loaded)
    q = box_states(two_link, count=64)
    features = model.features(np, q)
    activations = ["tanh", "tanh", "linear"]
    factor = mlp_apply(np, params["mass_inv"], features, activations).reshape(64, 2, 2)
    before = np.swapaxes(factor, 1, 2) @ factor + square.eps * np.eye(2)
    np.testing.assert_allclose(model.mass_inv(np, q), before, rtol=1e-14, atol=0.0)


def test_conditioning_check_names_a_collapsed_initial_mass_inverse(two_link: System) -> None:
    """The kit's check passes the default model and fails, in one line naming the seed and
    the ratio, the square factor with a floor eps = 1e-6 (it collapses to ~1e-5 at some q)."""

    class Collapsing(NeuralPH):
        @classmethod
        def make_settings(cls, hidden: tuple[int, ...] | None = None, **options: object) -> object:
            return super().make_settings(hidden, mass_factor="square", eps=1e-6, **options)

    backend = default_registry().reference_backend()
    check_mass_conditioning(NeuralPH, two_link, backend)
    with pytest.raises(
        ContractError, match=r"seed 0 is ill-conditioned .* a ratio of [\d.e+]+ >= 1000"
    ) as error:
        check_mass_conditioning(Collapsing, two_link, backend)
    assert "\n" not in str(error.value)


def test_a_stored_parameter_tree_rebuilds_the_factor_that_made_it(two_link: System) -> None:
    """An archived run stores only its parameters, and its model is rebuilt with today's
    default settings (``ModelChoice.of``): a tree of the square factor (key ``mass_inv``)
    still gives the square model, a Cholesky tree (``mass_cholesky``) the Cholesky one."""
    square = NeuralPHSettings(mass_hidden=(8, 8), mass_factor="square")
    cholesky = NeuralPHSettings(mass_hidden=(8, 8))
    old_tree = init_params(two_link, square, seed=3)
    assert "mass_inv" in old_tree and "mass_cholesky" not in old_tree
    rebuilt = NeuralPH(two_link, cholesky, old_tree)
    q = box_states(two_link, count=16)
    assert rebuilt.settings.mass_factor == "square"
    np.testing.assert_array_equal(
        rebuilt.mass_inv(np, q), NeuralPH(two_link, square, old_tree).mass_inv(np, q)
    )
    new_tree = init_params(two_link, cholesky, seed=3)
    assert "mass_cholesky" in new_tree and "mass_inv" not in new_tree
    assert NeuralPH(two_link, square, new_tree).settings.mass_factor == "cholesky"
