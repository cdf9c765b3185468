"""Third-party plugins: the contract kit catches broken plugins, the example package is
installed, listed, checked and swept, and ``phbench new-plugin`` writes a package whose own
tests (the kit included) pass once installed.

The kit itself runs over every registered plugin as this suite's matrix
(``tests/conftest.py::test_closed_loop[torsional-oes-jax]``, ...).
"""

from __future__ import annotations

import importlib.util
import re
import types
from pathlib import Path

import broken_plugins
import pytest
from cli_runner import run_cli
from distributions import install_distribution, installed_skeleton, run_phbench

from phbench.registry import REFERENCE_BACKEND, Registry, default_registry, load_registry
from phbench.results import load
from phbench.testing import CHECKS, Case, contract_cases, matrix_registry, run_case
from phbench.testing.cases import DECLARATION_CHECKS, MODEL_SCOPES, NOT_RUN

ROOT = Path(__file__).resolve().parents[1]
WITH_CONTROLLER = ("controller", "sweep")  # the scopes of the cases with a controller

STASHED = '''
"""u = -s k y with a scale s that init_params keeps on the controller object instead of in
the parameter tree: a controller made afresh to draw or certify stored parameters has none."""
from typing import Any

import numpy as np

from phbench import Controller, hookimpl


class StashedScale(Controller):
    name = "stashed_scale"
    passive = False

    def init_params(self, rng: np.random.Generator, ph: Any, task: Any) -> Any:
        self.scale = 0.5
        return {"log_gain": np.zeros(ph.m)}

    def control(self, t: Any, z: Any, params: Any, ph: Any, task: Any) -> Any:
        return -self.scale * ph.xp.exp(params["log_gain"]) * ph.passive_output(z)


@hookimpl
def phbench_controllers() -> list[type[Controller]]:
    return [StashedScale]
'''


@pytest.fixture(scope="module")
def registry() -> Registry:
    """The torch backend and the deliberately broken plugins, nothing else."""
    registry = Registry()
    registry.load_entry_points(["torch"])
    registry.register(broken_plugins, "broken_plugins", "broken-plugins", "0")
    return registry


def _case(name: str, check: str) -> Case:
    scope, _ = CHECKS[check]
    backend = "torch" if scope in ("backend", "controller") else None
    if scope == "controller":
        return Case(check, "good_spring", controller=name, backend=backend)
    return Case(check, name, backend=backend)


@pytest.mark.parametrize("name", sorted(broken_plugins.EXPECTED))
def test_each_defect_fails_the_check_that_names_it(registry: Registry, name: str) -> None:
    check, phrase = broken_plugins.EXPECTED[name]
    result = run_case(_case(name, check), registry)
    assert result.status == "fail", result
    assert phrase in result.reason, result.reason


def test_wrong_shapes_fail_the_declaration_and_no_case_runs_on_them(registry: Registry) -> None:
    """A plant declaring n = 2 with code for three joints: its declaration fails with the
    one line, the checks of the declaration alone pass, and no case that evaluates its
    functions runs (not run, not failed)."""
    results = [run_case(case, registry) for case in contract_cases(registry, {"third_joint"})]
    outcomes = {(r.case.check, r.status) for r in results if r.case.check in DECLARATION_CHECKS}
    assert outcomes == {("declaration", "fail"), ("tasks", "pass"), ("parameters", "pass")}
    [declaration] = [r for r in results if r.case.check == "declaration"]
    assert declaration.reason == broken_plugins.EXPECTED["third_joint"][1]
    rest = [r for r in results if r.case.check not in DECLARATION_CHECKS]
    assert {r.case.check for r in rest} >= {"power_balance", "closed_loop", "sweep_run"}
    assert {(r.status, r.reason) for r in rest} == {
        ("not run", NOT_RUN.format(system="third_joint"))
    }


def test_check_plugin_counts_cases_not_run_and_fails_on_them(tmp_path: Path) -> None:
    """The command's table says ``not run`` and its summary counts them; a run that holds
    only such cases exits 1 (the plugin is broken, not checked and passed)."""
    source = Path(broken_plugins.__file__).read_text()
    install_distribution(tmp_path, "broken-plugins", "0.1", {"broken_plugins": source})
    env = {"PHBENCH_PLUGINS": "broken_plugins,torch"}
    checks = ("--check", "declaration", "--check", "power_balance")
    result = run_cli("check-plugin", "third_coordinate", *checks, env=env, site=tmp_path)
    assert result.returncode == 1, result.stderr
    rows = {tuple(line.split()[:3]): line for line in result.stdout.splitlines()}
    failed = rows[("declaration", "third_coordinate", "fail")]
    assert broken_plugins.EXPECTED["third_coordinate"][1] in failed
    assert "broken_plugins.py:" in failed and " in potential)" in failed
    assert ("power_balance", "third_coordinate-torch", "not") in rows
    assert result.stdout.splitlines()[-1].startswith("0 passed, 1 failed, 0 skipped, 1 not run")
    alone = run_cli("check-plugin", "third_coordinate", *checks[2:], env=env, site=tmp_path)
    assert alone.returncode == 1, alone.stdout
    assert alone.stdout.splitlines()[-1].startswith("0 passed, 0 failed, 0 skipped, 1 not run")


def test_the_correct_spring_passes(registry: Registry) -> None:
    """Every system case of the correct plant passes (parity skipped: one backend)."""
    results = [
        run_case(case, registry)
        for case in contract_cases(registry, {"good_spring"})
        if case.controller is None
    ]
    not_of_a_system = {
        check
        for check, (scope, _) in CHECKS.items()
        if scope in {*WITH_CONTROLLER, "experiment", *MODEL_SCOPES}
    }
    assert {r.case.check for r in results} == set(CHECKS) - not_of_a_system
    assert [(r.case.check, r.status, r.reason) for r in results if r.status == "fail"] == []
    assert [r.case.check for r in results if r.status == "skip"] == ["backend_parity"]


def test_check_plugin_names_the_failed_property_and_state(tmp_path: Path) -> None:
    """The command prints a table row per case with the reason, and exits 1."""
    source = Path(broken_plugins.__file__).read_text()
    install_distribution(tmp_path, "broken-plugins", "0.1", {"broken_plugins": source})
    result = run_phbench(
        tmp_path,
        *("check-plugin", "negative_mass", "kinked_spring"),
        *("--check", "mass_inverse_spd", "--check", "finite_gradient"),
        env={"PHBENCH_PLUGINS": "broken_plugins,torch"},
    )
    assert result.returncode == 1, result.stderr
    rows = {tuple(line.split()[:3]): line for line in result.stdout.splitlines()}
    failed = rows[("mass_inverse_spd", "negative_mass-torch", "fail")]
    assert "M^-1(q) is not positive definite at q = (" in failed
    assert "drawn parameters mass=-" in failed
    failed = rows[("finite_gradient", "kinked_spring-torch", "fail")]
    assert "grad H is not finite at q = (0), p = (0)" in failed
    assert ("mass_inverse_spd", "kinked_spring-torch", "pass") in rows
    assert result.stdout.splitlines()[-1].startswith("2 passed, 2 failed, 0 skipped")


def test_sweep_run_fails_a_controller_that_only_a_sweep_breaks(tmp_path: Path) -> None:
    """The per-call checks pass a controller that keeps a constant on itself; its sweep run
    fails where the stored parameters are evaluated by a fresh controller, with the line."""
    install_distribution(tmp_path, "stashed-scale", "0.1", {"stashed_scale": STASHED})
    only = {"PHBENCH_PLUGINS": "stashed_scale,torch,torsional"}
    result = run_phbench(tmp_path, "check-plugin", "stashed_scale", env=only)
    assert result.returncode == 1, result.stdout + result.stderr
    rows = {tuple(line.split()[:3]): line for line in result.stdout.splitlines()}
    case = "torsional-stashed_scale-torch"
    for check in ("controller_shapes", "controller_determinism", "closed_loop"):
        assert (check, case, "pass") in rows, result.stdout
    failed = rows[("sweep_run", case, "fail")]
    assert (
        "the sweep run of torsional with stashed_scale on torch failed: AttributeError: "
        "'StashedScale' object has no attribute 'scale' (raised at "
    ) in failed
    assert "stashed_scale.py:" in failed and " in control)" in failed


def test_sweep_runs_one_backend_per_controller_unless_a_backend_is_checked() -> None:
    """A system or controller gets one sweep run per pairing, on the reference backend; a
    backend under test gets every pairing."""
    registry = matrix_registry(default_registry(), {"duffing"})
    sweeps = [case for case in contract_cases(registry, {"duffing"}) if case.check == "sweep_run"]
    assert {case.backend for case in sweeps} == {REFERENCE_BACKEND}
    assert sorted(case.controller for case in sweeps) == registry.names("controller")
    registry = matrix_registry(default_registry(), {"jax"})
    sweeps = [case for case in contract_cases(registry, {"jax"}) if case.check == "sweep_run"]
    assert {case.backend for case in sweeps} == {"jax"}
    pairs = len(registry.names("system")) * len(registry.names("controller"))
    assert len(sweeps) == pairs


def test_the_matrix_is_the_builtins_and_the_own_package_whatever_else_is_installed() -> None:
    """An unrelated installed plugin adds no case to another package's matrix, and the
    case list of a plugin is the same as on a registry of the built-ins and its package."""
    installed = default_registry()
    extra = load_registry()  # the installed plugins and an unrelated package of plants
    extra.register(broken_plugins, "broken_plugins", "broken-plugins", "0")
    for name in ("duffing", "oes", "torch", "neural_ph"):
        alone = contract_cases(matrix_registry(installed, {name}), {name})
        beside = contract_cases(matrix_registry(extra, {name}), {name})
        assert beside == alone, name
        assert not {case.system for case in beside} & set(broken_plugins.EXPECTED)
    widened = contract_cases(matrix_registry(extra, {"oes"}, installed=True), {"oes"})
    assert {case.system for case in widened} >= {"good_spring", "duffing", "planar"}


def test_an_unknown_plugin_is_one_line_naming_the_installed_ones() -> None:
    result = run_phbench(None, "check-plugin", "nosuch")
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1
    message = re.fullmatch(r"error: no plugin named 'nosuch' \(known: (.*)\)\n", result.stderr)
    assert message, result.stderr
    known = message[1].split(", ")
    assert known == sorted(known)
    assert {info.name for info in default_registry().all()} == set(known)
    assert {"colearn", "duffing", "eb_pbc", "planar", "torch", "neural_ph"} <= set(known)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("check-plugin",), "name at least one plugin"),
        (("new-plugin", "planar"), "a system named 'planar' is already installed"),
        (("new-plugin", "Bad-Name"), "plugin name 'Bad-Name' must be lower case"),
    ],
)
def test_user_errors_are_one_line(args: tuple[str, ...], message: str) -> None:
    result = run_phbench(None, *args)
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: {message}"), result.stderr
    assert len(result.stderr.splitlines()) == 1


# -- the example package (installed by `make setup`) --------------------------------------
def test_example_package_is_listed() -> None:
    result = run_phbench(None, "list", "--kind", "system")
    assert result.returncode == 0, result.stderr
    rows = [line.split() for line in result.stdout.splitlines()]
    expected = ["system", "duffing", "phbench-duffing", "0.1.0", "duffing"]
    assert expected in rows, "examples/duffing is not installed: run `make setup`"


@pytest.mark.long
def test_check_plugin_passes_on_the_example_package() -> None:
    result = run_phbench(None, "check-plugin", "duffing")
    assert result.returncode == 0, result.stdout + result.stderr
    checked = {line.split()[0] for line in result.stdout.splitlines()[1:-1]}
    model_checks = {check for check, (scope, _) in CHECKS.items() if scope in MODEL_SCOPES}
    # a system: no experiment kind, no model checks
    assert checked == set(CHECKS) - {"experiment_kind"} - model_checks
    assert " 0 failed, 0 skipped" in result.stdout.splitlines()[-1]


def test_check_plugin_declarations_of_every_builtin() -> None:
    """Every built-in's backend-free checks through the command (the physics of every
    built-in is this suite's matrix)."""
    checks = ("--check", "declaration", "--check", "tasks", "--check", "parameters")
    result = run_phbench(None, "check-plugin", "--all", *checks)
    assert result.returncode == 0, result.stdout
    cases = {line.split()[1] for line in result.stdout.splitlines()[1:-1]}
    assert {"planar", "torsional", "two_link", "duffing"} <= cases


def test_example_sweeps_next_to_a_builtin(tmp_path: Path) -> None:
    config = ROOT / "configs" / "plugin-example.yaml"
    result = run_phbench(None, "sweep", str(config), "--workers", "1", "--results", str(tmp_path))
    assert result.returncode == 0, result.stderr
    runs = load(tmp_path / "plugin-example")["runs"]
    assert sorted(set(runs["system.name"])) == ["duffing", "torsional"]
    assert set(runs["status"]) == {"ok"}


# -- the templates -------------------------------------------------------------------------
#: kind -> (plugin name, the pytest -k selection, its own tests, kit cases among those passed,
#: the scopes of the checks that must appear). Torch only: the jax half compiles for ~20 s and
#: checks the same code as the example package's run; one sweep_run for the system (the
#: example package's check-plugin runs the others), one built-in plant for the others.
SKELETONS = {
    "system": (
        "rotor",
        "not jax and not parity and (not sweep_run or oes)",
        {"test_undamped_period_is_two_pi_sqrt_m_over_k"},
        {"test_power_balance[rotor-torch]", "test_sweep_run[rotor-oes-torch]"},
        ("system", "backend", "controller", "sweep"),
    ),
    "controller": (
        "shaper",
        "not conftest or torsional-shaper-torch",
        {"test_at_rest_only_the_shaped_spring_acts"},
        {"test_closed_loop[torsional-shaper-torch]", "test_sweep_run[torsional-shaper-torch]"},
        ("controller", "sweep"),
    ),
    "backend": (
        "relay",
        "not conftest or torsional-relay or torsional-pd_plus-relay",
        {"test_rk4_integrates_a_decay", "test_grad_is_per_sample"},
        {"test_power_balance[torsional-relay]", "test_sweep_run[torsional-pd_plus-relay]"},
        ("backend", "controller", "sweep"),
    ),
}


#: kind -> (plugin name, the kit checks its written plugin must pass beside the built-ins,
#: on torsional and torch): the default tier's check of the templates' code, in process; the
#: installed package and its own pytest run are the ``long`` test below
WRITTEN = {
    "system": ("rotor", ("declaration", "tasks", "parameters", "power_balance", "closed_loop")),
    "controller": ("shaper", ("controller_shapes", "controller_determinism", "closed_loop")),
    "backend": ("relay", ("finite_gradient", "power_balance", "energy_conservation")),
}


def _written_plugin(tmp_path: Path, name: str, kind: str) -> types.ModuleType:
    """The plugin module ``phbench new-plugin NAME --kind KIND`` writes, imported from the
    written file (not installed)."""
    result = run_cli("new-plugin", name, "--kind", kind, "--dir", str(tmp_path))
    assert result.returncode == 0, result.stderr
    path = tmp_path / f"phbench-{name}" / f"phbench_{name}.py"
    spec = importlib.util.spec_from_file_location(f"phbench_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("kind", sorted(WRITTEN))
def test_new_plugin_writes_a_plugin_that_passes_the_kit(tmp_path: Path, kind: str) -> None:
    """The written module registers one plugin of its kind, and it passes the kit's checks
    with a built-in plant, controller and backend."""
    name, checks = WRITTEN[kind]
    registry = Registry()
    registry.load_entry_points(["torch", "torsional", "pd_plus"])
    registry.register(_written_plugin(tmp_path, name, kind), name, f"phbench-{name}", "0.1.0")
    assert name in registry.names(kind)  # type: ignore[arg-type]
    plugins = {"system": "torsional", "controller": "pd_plus", "backend": "torch", kind: name}
    results = []
    for check in checks:
        scope, _ = CHECKS[check]
        case = Case(
            check,
            plugins["system"],
            controller=plugins["controller"] if scope == "controller" else None,
            backend=plugins["backend"] if scope in ("backend", "controller") else None,
        )
        results.append(run_case(case, registry))
    assert [(r.case.test_name, r.status, r.reason) for r in results if r.status != "pass"] == []


@pytest.mark.long
@pytest.mark.parametrize("kind", sorted(SKELETONS))
def test_new_plugin_skeleton_installs_and_passes_its_tests(tmp_path: Path, kind: str) -> None:
    """Write the skeleton of a kind, pip-install it into a folder and run its pytest: its own
    tests and the kit's cases, collected through the one conftest line."""
    name, selection, own, cases, scopes = SKELETONS[kind]
    _, output = installed_skeleton(tmp_path, name, kind, selection)
    passed = set(re.findall(r"::(\S+) PASSED", output))
    assert own | cases <= passed, output[-3000:]
    kit = {name.split("[")[0].removeprefix("test_") for name in passed - own}
    assert kit == {check for check, (scope, _) in CHECKS.items() if scope in scopes}


def test_every_public_name_is_documented() -> None:
    """The plugin API is ``phbench.__all__``, and docs/plugins.md lists every name of it."""
    import phbench

    text = (ROOT / "docs" / "plugins.md").read_text()
    assert [name for name in phbench.__all__ if f"`{name}`" not in text] == []
