"""The accuracy studies as sweep configs (``configs/studies/``): each validates and expands
to the runs its header describes, its doc quotes the ``phbench`` commands of that header,
and at toy sizes (the study's axes, tiny runs on torch, a config written to tmp_path) those
commands print the tables the doc cites."""

from __future__ import annotations

import shlex
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml
from cli_runner import CliResult, run_cli
from tiny_options import FIT, POLICY

from phbench.experiments.policy import PolicyOptions
from phbench.policy.paradigms import SEED_PERTURBATION
from phbench.sweep.config import load_config, read_yaml
from phbench.sweep.expand import expand

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "configs" / "studies"
#: study -> the doc that gives its commands and says what its tables hold
DOCS = {
    "model-learning": "docs/models.md",
    "policy-training": "docs/controllers.md",
    "certificates": "docs/certificates.md",
}
#: the backend of the toy runs: torch compiles nothing, so a run takes a second or two
TORCH = {"name": "torch", "dtype": "float64"}
#: the certificate's samples in the toy runs (``phbench.certify.DomainSettings``); the
#: numbers at the run's own settings are tested in test_certify.py
COARSE_DOMAIN = {"grid_points": 21, "quasi_random": 256, "lattice_points": 5, "times": 2}
#: the toy policy runs, smaller still than ``POLICY``: the shares of time that do not scale
#: with the sizes (the gain grid, the saved trajectories) left out
TOY_POLICY = POLICY | {
    "horizon": 0.1,
    "test": 4,
    "eval_horizon": 0.2,
    "saved_trajectories": 0,
    "gain_grid": False,
}


def header_commands(name: str) -> list[list[str]]:
    """The ``phbench`` commands of a study's header comment, as argv without ``phbench``."""
    lines = (STUDIES / f"{name}.yaml").read_text().splitlines()
    prefix = "#   phbench "
    return [shlex.split(line.removeprefix("#   "))[1:] for line in lines if line.startswith(prefix)]


def reading_commands(name: str) -> list[list[str]]:
    """The header's commands that read the sweep's folder (all but ``sweep``)."""
    return [argv for argv in header_commands(name) if argv[0] != "sweep"]


def run_on(store: Path, argv: list[str]) -> CliResult:
    """``phbench ARGV`` in this process, the study's folder ``results/NAME`` read as
    ``store`` (also inside a longer path: ``results/NAME/csv``)."""
    words = [word.replace(f"results/{store.name}", str(store)) for word in argv]
    result = run_cli(*words)
    assert result.returncode == 0, result.stderr
    return result


def sweep_toy(name: str, tmp_path: Path, options: dict[str, Any], axes: dict[str, Any]) -> Path:
    """The study ``name`` with its base options updated by ``options``, the values of its
    swept keys by ``axes`` (a grid's or a zip's) and every run on ``TORCH``, swept in this
    process from a config in ``tmp_path``; its results folder."""
    config = read_yaml(STUDIES / f"{name}.yaml")
    config["base"]["backend"] = TORCH
    config["base"]["options"] |= options
    sweep = config["sweep"]
    for key, values in axes.items():
        [holder] = [axis for axis in [sweep.get("grid", {}), *sweep.get("zip", [])] if key in axis]
        holder[key] = values
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(config))
    results = tmp_path / "results"
    swept = run_cli("sweep", str(path), "--results", str(results), "--workers", "1")
    assert swept.returncode == 0, swept.stderr
    return results / name


def table_rows(markdown: str) -> list[dict[str, str]]:
    """The rows of the first Markdown table in ``markdown``, each by its header's names."""
    lines = [line for line in markdown.splitlines() if line.startswith("|")]
    header, _, *body = [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]
    return [dict(zip(header, row, strict=True)) for row in body]


def swept_values(name: str, *keys: str) -> list[tuple[Any, ...]]:
    """For each run of the full study (its run order), the spec values at dotted ``keys``."""

    def value(spec: dict[str, Any], key: str) -> Any:
        for part in key.split("."):
            spec = spec[part]
        return spec

    path = STUDIES / f"{name}.yaml"
    runs = expand(load_config(path), str(path))
    return [tuple(value(run.spec, key) for key in keys) for run in runs]


@pytest.mark.parametrize("name", sorted(DOCS))
def test_a_study_validates_and_its_doc_gives_its_commands(name: str) -> None:
    validated = run_cli("validate", str(STUDIES / f"{name}.yaml"))
    assert validated.returncode == 0, validated.stderr
    assert f"configs/studies/{name}.yaml: ok" in validated.stdout
    doc = (ROOT / DOCS[name]).read_text()
    commands = header_commands(name)
    assert ["sweep", f"configs/studies/{name}.yaml"] in commands
    for argv in commands:
        assert shlex.join(["phbench", *argv]) in doc, f"{DOCS[name]} lacks {argv}"


def test_every_study_in_the_folder_is_documented() -> None:
    assert {path.stem for path in STUDIES.glob("*.yaml")} == set(DOCS)


def test_model_learning_runs_each_plant_backend_and_spring_once() -> None:
    keys = ("system.name", "backend.name", "experiment.options.spring")
    assert swept_values("model-learning", *keys) == [
        ("torsional", "jax", True),
        ("planar", "jax", True),
        ("torsional", "torch", True),
        ("planar", "torch", True),
        ("two_link", "jax", True),
        ("torsional", "jax", False),
    ]
    # the one-link runs on JAX are the archive's seed-0 runs of model-prediction
    study = STUDIES / "model-learning.yaml"
    paper = ROOT / "configs" / "paper" / "model-prediction.yaml"
    ids = {run.run_id for run in expand(load_config(study), str(study))}
    archived = {
        run.run_id for run in expand(load_config(paper), str(paper)) if run.spec["seed"] == 0
    }
    assert len(archived) == 2 and archived <= ids


def test_model_learning_prints_the_metrics_per_plant_and_writes_the_error_tables(
    tmp_path: Path,
) -> None:
    options = FIT | {"mass_hidden": [4]}
    runs = 6
    axes = {
        "base.backend.name": ["torch"] * runs,
        "base.options.epochs": [2] * runs,
        "base.options.patience": [1] * runs,
    }
    store = sweep_toy("model-learning", tmp_path, options, axes)
    report, summary = reading_commands("model-learning")
    printed = run_on(store, report).stdout
    assert "err_final mean [95 % CI]" in printed and "mass_inv_error mean [95 % CI]" in printed
    groups = {(row["system"], row["backend"], row["spring"]) for row in table_rows(printed)}
    assert groups == {
        ("planar", "torch", "True"),
        ("torsional", "torch", "False"),
        ("torsional", "torch", "True"),
        ("two_link", "torch", "True"),
    }
    run_on(store, summary)
    csv = store / "csv"
    bands = pd.read_csv(csv / "rollout_error.csv")
    assert {"err_lo", "err_hi", "plain_mean"} <= set(bands.columns)
    assert (bands["err_lo"] <= bands["err_hi"]).all()
    components = pd.read_csv(csv / "component_error.csv")
    assert {"raw_error", "aligned_error"} <= set(components.columns)
    assert {"mass_inv", "grad_potential", "input_matrix"} <= set(components["component"])


def test_policy_training_trains_every_controller_at_both_effort_weights() -> None:
    keys = ("experiment.options.controller", "experiment.options.eta", "experiment.options.iters")
    runs = swept_values("policy-training", *keys)
    assert sorted(runs) == sorted(
        (controller, eta, iters)
        for eta in (1e-2, 1e-3)
        for controller, iters in (("oes", 60), ("pd_plus", 30), ("eb_pbc", 30), ("neural", 60))
    )


def test_policy_training_prints_one_row_per_controller_and_effort_weight(tmp_path: Path) -> None:
    store = sweep_toy("policy-training", tmp_path, TOY_POLICY, {"base.options.iters": [2] * 4})
    [report] = reading_commands("policy-training")
    printed = run_on(store, report).stdout
    rows = {(row["controller"], row["eta"]) for row in table_rows(printed)}
    controllers = ("oes", "pd_plus", "eb_pbc", "neural")
    assert rows == {(name, eta) for name in controllers for eta in ("0.01", "0.001")}
    assert "a smoke test, not a comparison" in printed  # one seed
    table = pd.read_csv(store / "report" / "table.csv").set_index(
        ["experiment.options.controller", "experiment.options.eta"]
    )
    # on the torsional plant eb_pbc and pd_plus are one law: the same episodes
    for eta in (0.01, 0.001):
        same = table.loc[("eb_pbc", eta), "effort_u2_mean"]
        assert same == pytest.approx(table.loc[("pd_plus", eta), "effort_u2_mean"], rel=1e-12)


def test_certificates_perturb_by_scales_of_the_seed_errors() -> None:
    keys = ("system.name", "experiment.options.paradigm", "experiment.options.perturbation")
    runs = swept_values("certificates", *keys)
    scaled = [
        {role: scale * error for role, error in SEED_PERTURBATION.items()} for scale in (0.5, 1, 2)
    ]
    for system in ("torsional", "two_link"):
        mine = [(paradigm, errors) for name, paradigm, errors in runs if name == system]
        assert mine[0] == ("exact", None)
        assert [paradigm for paradigm, _ in mine[1:]] == ["perturbed"] * 3
        for (_, errors), expected in zip(mine[1:], scaled, strict=True):
            assert errors == pytest.approx(expected, rel=1e-12)


@pytest.fixture
def coarse_certificates(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every run's certificate on ``COARSE_DOMAIN`` (seconds, not minutes)."""
    settings = PolicyOptions.certificate_settings

    def coarse(options: PolicyOptions) -> Any:
        chosen = settings(options)
        return replace(chosen, domain=replace(chosen.domain, **COARSE_DOMAIN))

    monkeypatch.setattr(PolicyOptions, "certificate_settings", coarse)


@pytest.mark.usefixtures("coarse_certificates")
def test_certificates_print_xi_and_the_bound_growing_with_the_mismatch(tmp_path: Path) -> None:
    options = {key: value for key, value in TOY_POLICY.items() if key != "certificate"}
    axes = {"base.system.name": ["torsional"]}
    store = sweep_toy("certificates", tmp_path, options, axes)
    certify, report = reading_commands("certificates")
    lines = run_on(store, certify).stdout.splitlines()
    header = lines[0].split()
    assert header[:3] == ["run_id", "strict", "min"] and len(lines) == 5
    by_run = dict(line.split(maxsplit=1) for line in lines[1:])
    groups = {
        (row["paradigm"], row["stiffness"]) for row in table_rows(run_on(store, report).stdout)
    }
    stiffness = [SEED_PERTURBATION["stiffness"] * scale for scale in (0.5, 1, 2)]
    assert groups == {("exact", "nan"), *(("perturbed", f"{error:g}") for error in stiffness)}
    text = (store / "report" / "report.md").read_text()
    section = table_rows(text.split("## Stability certificates")[1])
    assert {row["run"].strip("`") for row in section} == set(by_run)
    by_label = {row["group"]: row for row in section}
    labels = [
        "torsional, exact, stiffness=nan",
        *(f"torsional, perturbed, stiffness={error:g}" for error in stiffness),
    ]
    assert sorted(by_label) == sorted(labels)
    xi = [float(by_label[label]["xi"]) for label in labels]
    bound = [float(by_label[label]["bound r"]) for label in labels]
    assert abs(xi[0]) < 1e-9 and xi == sorted(xi) and bound == sorted(bound)
