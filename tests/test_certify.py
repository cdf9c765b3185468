"""Stability certificates: the analytic PD+ case, xi = 0 when the model is the plant, xi
growing with the model mismatch, connected sublevel sets (on a lattice and on scattered
states), the sample sizes for every n, A5's resting floor, no certificate on a saddle of
H_d, and the store / CLI path (with a 3-DOF plant of tests/certify_plants.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import certify_plants
import numpy as np
import pandas as pd
import pytest
from cli_runner import run_cli
from distributions import install_distribution
from tiny_options import POLICY

from phbench import PortHamiltonian, default_registry
from phbench.certify import CertifySettings, DomainSettings, certify
from phbench.certify.cover import LatticeCover, ScatteredCover, cover_of
from phbench.certify.domain import Domain, component_lattice, farthest_at_rest
from phbench.certify.equilibrium import Equilibrium
from phbench.certify.sublevel import component, largest_inside_level, members
from phbench.certify.summary import summary_table
from phbench.cli.main import main
from phbench.controller import ControllerSettings
from phbench.policy.paradigms import SEED_PERTURBATION, perturbed_system
from phbench.sweep.backfill import certify_folder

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


def test_sublevel_states_per_n_lattice_up_to_the_budget_then_quasi_random() -> None:
    """At the defaults the lattice stays for n = 1, 2 (201^2 and 15^4 nodes, the archive's
    certificates unchanged); from n = 3 on (15^6 > 65536) the cover is ``states`` Halton
    points, and every array of its size has that many rows."""
    settings = DomainSettings()
    sizes = {}
    for n in (1, 2):
        domain = Domain(-np.ones(2 * n), np.ones(2 * n))
        cover = cover_of(domain, settings)
        assert isinstance(cover, LatticeCover)
        np.testing.assert_array_equal(cover.coordinates, component_lattice(domain, settings)[0])
        sizes[n] = len(cover.coordinates)
    assert sizes == {1: 201**2, 2: 15**4}
    small = DomainSettings(states=1000)
    for n in (3, 4):
        cover = cover_of(Domain(-np.ones(2 * n), np.ones(2 * n)), small)
        assert isinstance(cover, ScatteredCover)
        assert cover.coordinates.shape == (1000, 2 * n)
        assert cover.adjacency.shape == (1000, 1000) and cover.boundary.shape == (1000,)
    with pytest.raises(Exception, match="states must be >= 16, got 3"):
        DomainSettings(states=3)


def test_scattered_sublevel_components_match_the_lattice_on_the_double_well() -> None:
    """The double well of the lattice test on 4096 Halton states: the wells split below
    H = 1 and merge above, the largest set inside the box is H = 4 less the boundary
    layer (p within h / 2 of +-2, h = 4096^(-1/2) of the box)."""
    domain = Domain(np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    cover = cover_of(domain, DomainSettings(grid_points=101, states=4096))
    assert isinstance(cover, ScatteredCover)
    nodes = cover.coordinates
    energy = (nodes[:, 0] ** 2 - 1) ** 2 + nodes[:, 1] ** 2
    seed = int(cover.nearest(np.array([[1.0, 0.0]]))[0])
    assert cover.largest_inside_level(energy, seed) == pytest.approx(4.0 - 4 / 64, abs=0.08)
    states = np.array([[1.0, 0.0], [-1.0, 0.0], [np.nan, 0.0]])
    with np.errstate(invalid="ignore"):
        state_energy = (states[:, 0] ** 2 - 1) ** 2 + states[:, 1] ** 2
    right = cover.component(energy, seed, 0.5)
    assert 0 < right.mean() < 0.5
    assert cover.members(right, states, state_energy, 0.5).tolist() == [True, False, False]
    merged = cover.component(energy, seed, 1.5)
    assert cover.members(merged, states, state_energy, 1.5).tolist() == [True, True, False]


def test_the_resting_state_farthest_from_z_d_per_coordinate() -> None:
    """Ends of the box, or the point opposite z_d (|wrapped error| = pi) of a periodic
    coordinate whose interval holds it; qdot = 0 clipped into the box."""
    domain = Domain(np.array([-2.0, 0.1, -1.0, 0.5]), np.array([2 * math.pi, 1.0, 1.0, 2.0]))
    np.testing.assert_allclose(
        farthest_at_rest(domain, np.zeros(4), (False, True)), [2 * math.pi, 1.0, 0.0, 0.5]
    )
    np.testing.assert_allclose(
        farthest_at_rest(domain, np.zeros(4), (True, False)), [math.pi, 1.0, 0.0, 0.5]
    )


def test_a_zero_hessian_eigenvalue_within_rounding_is_no_strict_minimum() -> None:
    state = np.zeros(2)
    assert Equilibrium(state, 0.0, np.array([1e-3, 50.0]), 0.0).strict_minimum
    assert not Equilibrium(state, 0.0, np.array([1e-12, 50.0]), 0.0).strict_minimum
    assert not Equilibrium(state, 0.0, np.array([-0.981, 1.0]), 0.0).strict_minimum


THREE_DOF = CertifySettings(
    DomainSettings(quasi_random=2048, states=2048, times=3), test=16, eval_horizon=1.0
)


def three_carts_certificate(backend):  # type: ignore[no-untyped-def]
    system = certify_plants.ThreeCarts()
    plant = PortHamiltonian(system, backend)
    params = {"log_kp": np.log([2.0] * 3), "log_kd": np.log([1.5] * 3)}
    return certify(controller("pd_plus"), params, plant, plant, system.task("hold"), THREE_DOF)


def test_eps_diss_reaches_the_resting_floor_and_shares_are_estimates_for_n_3(backend) -> None:  # type: ignore[no-untyped-def]
    """PD+ (Kp = 2, Kd = 1.5) on the exact 3-cart plant, D = [-0.5, 0.5]^6: A5's residual
    rho ||z||^2 - qdot^T (D + Kd) qdot = rho ||q||^2 - (1.8 - rho) ||qdot||^2 peaks at rest
    at a corner of the q-box, rho * 3 * 0.5^2 = 7.5e-4 (a quasi-random set alone gives 0),
    so r = sqrt(0.75). H_d = ||qdot||^2 / 2 + ||q||^2 first leaves D at qdot_i = +-0.5
    (H_d = 0.125): the certified level is at most that, its share an estimate over the
    option's 2048 states."""
    table = three_carts_certificate(backend)
    design, true = values(table, "design"), values(table)
    rho = THREE_DOF.rho
    assert design["eps_diss"] == pytest.approx(rho * 0.75, rel=1e-9)
    at = json.loads(table.query("check == 'eps_diss'")["at"].item())
    np.testing.assert_allclose(at[:6], [-0.5, -0.5, -0.5, 0.0, 0.0, 0.0], atol=1e-12)
    assert table.query("check == 'eps_diss'")["samples"].item() == (2048 + 1) * 3
    assert table.query("check == 'xi'")["samples"].item() == 2048 * 3
    assert true["bound"] == pytest.approx(math.sqrt(0.75), rel=1e-6)
    assert 0.05 < true["certified_level"] <= 0.125
    share = table.query("check == 'certified_fraction'")
    assert share["samples"].item() == 2048 and 0 < share["value"].item() < 0.05
    assert share["note"].item() == "share estimated over 2048 quasi-random states of D"
    assert table.query("check == 'bound_level'")["samples"].item() == 2048 + 512


def test_a_saddle_of_the_closed_loop_energy_has_no_certificate(backend) -> None:  # type: ignore[no-untyped-def]
    """Pure damping injection on the upright pendulum: H_d = H has a saddle at z* = (pi, 0)
    (d^2 V / dq^2 = -m g l = -9.81), so nothing is certified, in one note."""
    system = REGISTRY.system("planar")
    plant = PortHamiltonian(system, backend)
    table = certify(
        certify_plants.DampingInjection(),
        {"log_kd": np.zeros(1)},
        plant,
        plant,
        system.task("swingup"),
        SMALL,
    )
    true = values(table)
    assert true["strict_minimum"] == 0
    assert true["hessian_min_eigenvalue"] == pytest.approx(-9.81, rel=1e-6)
    assert true["certified_fraction"] == 0
    assert not {"certified_level", "bound_level", "counterexamples"} & set(table["check"])
    note = (
        "no strict minimum of the closed-loop energy at z_d: smallest Hessian eigenvalue "
        "-9.81; no certificate"
    )
    assert table.query("check == 'certified_fraction'")["note"].item() == note
    assert summary_table(table.assign(run_id="r"))["note"].item() == note


@pytest.fixture(scope="module")
def carts_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A site whose entry point registers tests/certify_plants.py."""
    site = tmp_path_factory.mktemp("site")
    install_distribution(site, "certify-plants", "0.1", {}, {"certify_plants": "certify_plants"})
    return site


def test_certify_reports_progress_and_sample_sizes_over_a_3dof_store(
    carts_site: Path, tmp_path: Path
) -> None:
    """``phbench certify`` of a store of 2 runs on the 3-cart plant: a progress line per run
    as it goes, the sample sizes stated, ``--states`` states per sublevel set."""
    gains = {key: value for key, value in POLICY.items() if key != "hidden"}  # no networks
    options = gains | {"controller": "pd_plus"}
    config = {
        "name": "carts",
        "experiment": {"kind": "policy"},
        "base": {
            "system": {"name": "three_carts"},
            "task": "hold",
            "backend": {"name": "torch", "dtype": "float64"},
            "options": options,
        },
        "sweep": {"grid": {"base.options.controller": ["pd_plus", "eb_pbc"]}, "seeds": [0]},
    }
    path = tmp_path / "carts.yaml"
    path.write_text(json.dumps(config))  # JSON is YAML
    results = tmp_path / "results"
    sweep = ("sweep", str(path), "--results", str(results), "--workers", "1")
    swept = run_cli(*sweep, site=carts_site)
    assert swept.returncode == 0, swept.stderr
    folder = results / "carts"
    wrong = run_cli("certify", str(folder), "--states", "3", site=carts_site)
    assert (wrong.returncode, wrong.stderr) == (2, "error: --states must be at least 16, got 3\n")
    done = run_cli("certify", str(folder), "--states", "256", site=carts_site)
    assert done.returncode == 0, done.stderr
    progress = done.stderr.splitlines()
    run_ids = sorted(path.name for path in (folder / "runs").iterdir())
    sizes = (
        "maxima over 229376 (state, time) samples; "
        "certified share estimated over 256 quasi-random states of D"
    )
    for index, run_id in enumerate(run_ids, start=1):
        prefix = f"[{index}/2] run {run_id}: "
        assert f"{prefix}computing the certificates table" in progress
        [finished] = [line for line in progress if line.startswith(prefix + "computed in ")]
        assert finished.endswith(f" s: {sizes}")
    table = done.stdout.splitlines()
    assert len(table) == 3 and all("share estimated over 256" in line for line in table[1:])
    stored = certify_folder(folder)
    assert all(values(table)["certified_fraction"] >= 0 for table in stored.values())
    for outcome in stored.values():
        assert outcome.query("check == 'certified_fraction'")["samples"].item() == 256
    again = run_cli("certify", str(folder), site=carts_site)
    reused = [line.split(": ", 1)[1] for line in again.stderr.splitlines()]
    assert reused == [f"stored: {sizes}"] * 2
