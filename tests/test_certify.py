"""Stability certificates: the analytic PD+ case, xi = 0 when the model is the plant, xi
growing with the model mismatch, connected sublevel sets, and the store / CLI path."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from phbench import PortHamiltonian, default_registry
from phbench.certify import CertifySettings, DomainSettings, certify
from phbench.certify.domain import Domain, component_lattice
from phbench.certify.sublevel import component, largest_inside_level, members
from phbench.cli.main import main
from phbench.controller import ControllerSettings
from phbench.policy.paradigms import SEED_PERTURBATION, perturbed_system
from phbench.sweep.certificates import certify_folder

REGISTRY = default_registry()
SMALL = CertifySettings(
    DomainSettings(grid_points=81, quasi_random=2048, lattice_points=9, times=3),
    test=16,
    eval_horizon=1.0,
)
KP, KD = 3.5, 3.27


@pytest.fixture(scope="module")
def backend():  # type: ignore[no-untyped-def]
    return REGISTRY.backend("torch", dtype="float64")


def controller(name: str):  # type: ignore[no-untyped-def]
    return REGISTRY.info("controller", name).factory(ControllerSettings(hidden=16))


def values(table: pd.DataFrame, model: str = "true") -> dict[str, float]:
    rows = table[table["model"] == model]
    return dict(zip(rows["check"], rows["value"], strict=True))


def pd_plus_certificate(backend, design_errors=None):  # type: ignore[no-untyped-def]
    system = REGISTRY.system("torsional")
    plant = PortHamiltonian(system, backend)
    design_system = system if design_errors is None else perturbed_system(system, design_errors)
    design = PortHamiltonian(design_system, backend)
    params = {"log_kp": np.log([KP]), "log_kd": np.log([KD])}
    return certify(controller("pd_plus"), params, plant, design, system.task("swingup"), SMALL)


def test_pd_plus_on_the_exact_torsional_plant_matches_the_hand_derivation(backend) -> None:  # type: ignore[no-untyped-def]
    """H_d = p^2 / (2 J) + kp (q - pi)^2 / 2: Hessian (kp, 1/J) at z_d = z*; dH_d/dt =
    -(d + kd) qdot^2 exactly, so xi = 0; A5's residual is rho max (q - pi)^2 over D at p = 0,
    i.e. rho (3 pi)^2 at q = -2 pi, and the bound r = sqrt(eps_diss / rho) = 3 pi."""
    table = pd_plus_certificate(backend)
    system = REGISTRY.system("torsional")
    inertia, friction = system.values["inertia"], system.values["friction"]
    true = values(table)
    assert true["equilibrium_offset"] < 1e-9 and true["gradient_norm"] < 1e-9
    hessian = table.query("check == 'hessian_min_eigenvalue' and model == 'true'")["note"].item()
    eigenvalues = sorted(float(x) for x in hessian.split(","))
    np.testing.assert_allclose(eigenvalues, sorted([KP, 1 / inertia]), rtol=1e-6)
    assert true["strict_minimum"] == 1
    assert abs(true["xi"]) < 1e-9
    assert true["eps"] == 0 and true["eps_G"] == 0 and true["eps_R"] == 0
    design = values(table, "design")
    rho = SMALL.rho
    assert design["eps_diss"] == pytest.approx(rho * (3 * math.pi) ** 2, rel=1e-9)
    at = json.loads(table.query("check == 'eps_diss'")["at"].item())
    np.testing.assert_allclose(at[:2], [-2 * math.pi, 0.0], atol=1e-6)
    assert design["damping_min"] == pytest.approx(KD, rel=1e-12)
    assert true["closed_loop_damping_at_equilibrium"] == pytest.approx(KD + friction, rel=1e-12)
    assert true["bound"] == pytest.approx(3 * math.pi, rel=1e-9)
    # the certified set is bounded by the momentum faces: H_d = pi^2 / (2 J) at p = +-pi
    assert true["certified_level"] == pytest.approx(math.pi**2 / (2 * inertia), rel=1e-2)
    assert true["counterexamples"] == 0


def test_xi_vanishes_when_the_model_is_the_plant_for_oes(backend) -> None:  # type: ignore[no-untyped-def]
    """Lemma 1 on a fully actuated model: dH_d/dt = -grad H_d^T (R + G K G^T) grad H_d, so
    with the plant as the design model xi is zero for any parameters (n = 1 grid, n = 2
    quasi-random), and K* >= kappa."""
    for name in ("torsional", "two_link"):
        system = REGISTRY.system(name)
        task = system.task("swingup")
        plant = PortHamiltonian(system, backend)
        oes = controller("oes")
        params = oes.init_params(np.random.default_rng(1), plant, task)
        rng = np.random.default_rng(2)
        params["potential"][-1]["w"] = rng.normal(0, 0.3, params["potential"][-1]["w"].shape)
        params["damping"][-1]["w"] = rng.normal(0, 0.3, params["damping"][-1]["w"].shape)
        table = certify(oes, params, plant, plant, task, SMALL)
        true = values(table)
        assert abs(true["xi"]) < 1e-8, name
        assert values(table, "design")["damping_min"] >= oes.settings.kappa
        assert table.query("check == 'xi'")["samples"].item() == (
            81**2 * 3 if name == "torsional" else 2048 * 3
        )


def test_xi_grows_with_the_model_mismatch(backend) -> None:  # type: ignore[no-untyped-def]
    sizes = (0.25, 0.5, 1.0)
    residuals = []
    for size in sizes:
        errors = {key: size * value for key, value in SEED_PERTURBATION.items()}
        residuals.append(values(pd_plus_certificate(backend, errors))["xi"])
    assert 0 < residuals[0] < residuals[1] < residuals[2]


def test_the_neural_policy_has_no_certificate(backend) -> None:  # type: ignore[no-untyped-def]
    system = REGISTRY.system("torsional")
    plant = PortHamiltonian(system, backend)
    neural = controller("neural")
    task = system.task("swingup")
    params = neural.init_params(np.random.default_rng(0), plant, task)
    table = certify(neural, params, plant, plant, task, SMALL)
    assert table["check"].tolist() == ["passivity"]
    assert table["note"].item() == "not applicable: controller 'neural' has no passivity structure"


def test_sublevel_components_are_split_at_the_barrier() -> None:
    """H = (q^2 - 1)^2 + p^2 on [-2, 2]^2: the wells at q = +-1 merge at H = 1 (q = 0), the
    merged set first touches the box at H = 4 (p = +-2)."""
    domain = Domain(np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    settings = DomainSettings(grid_points=161)
    nodes, points = component_lattice(domain, settings)
    energy = (nodes[:, 0] ** 2 - 1) ** 2 + nodes[:, 1] ** 2
    seed = int(np.argmin((nodes[:, 0] - 1) ** 2 + nodes[:, 1] ** 2))
    assert largest_inside_level(energy, points, seed) == pytest.approx(4.0, abs=0.02)
    right = component(energy, points, seed, 0.5)
    states = np.array([[1.0, 0.0], [-1.0, 0.0]])
    state_energy = (states[:, 0] ** 2 - 1) ** 2 + states[:, 1] ** 2
    inside = members(right, points, domain, states, state_energy, 0.5)
    assert inside.tolist() == [True, False]
    merged = component(energy, points, seed, 1.5)
    assert members(merged, points, domain, states, state_energy, 1.5).tolist() == [True, True]
    diverged = np.array([[np.nan, 0.0], [np.inf, -np.inf], [1.0, 0.0]])
    with np.errstate(invalid="ignore"):
        energies = (diverged[:, 0] ** 2 - 1) ** 2 + diverged[:, 1] ** 2
    # a diverged episode's states are in no set (no index error on the lattice either)
    assert members(merged, points, domain, diverged, energies, 1.5).tolist() == [False, False, True]


def test_certify_command_adds_the_table_to_stored_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "tiny.yaml"
    config.write_text(
        "name: tiny\nexperiment: {kind: policy}\n"
        "base:\n  system: {name: torsional}\n  task: swingup\n  backend: {name: torch}\n"
        "  options: {controller: pd_plus, iters: 1, batch: 4, horizon: 0.2, test: 4,\n"
        "            eval_horizon: 0.4, gain_grid: false, certificate: false,\n"
        "            saved_trajectories: 0}\n"
        "sweep:\n  grid: {base.options.paradigm: [exact, perturbed]}\n  seeds: [0]\n"
    )
    assert (
        main(["sweep", str(config), "--results", str(tmp_path / "results"), "--workers", "1"]) == 0
    )
    folder = tmp_path / "results" / "tiny"
    assert not list(folder.glob("runs/*/certificates.parquet"))
    capsys.readouterr()
    assert main(["certify", str(folder)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].split()[:3] == ["run_id", "strict", "min"] and len(printed) == 3
    outcomes = certify_folder(folder)  # now read back from the store
    assert len(outcomes) == 2
    tables = [table for table in outcomes.values() if isinstance(table, pd.DataFrame)]
    assert len(tables) == 2
    xi = sorted(values(table)["xi"] for table in tables)
    assert abs(xi[0]) < 1e-9 < xi[1]  # exact, then perturbed
    from phbench.report.data import load_results

    assert len(load_results(folder).table("certificates")) == sum(map(len, tables))
