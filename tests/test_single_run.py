"""The single-run commands (simulate, fit-model, train-policy, colearn) are generated from
the experiment kinds: their flags are the kinds' YAML keys, and a run of one is a sweep of
one run (same run id, same tables)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from cli_runner import CliResult, run_cli
from test_sweep_run import assert_same_tables
from tiny_options import COLEARN, FIT, POLICY

import phbench.results as results
from phbench.cli.main import build_parser
from phbench.experiments.base import get_kind, kind_names

#: The shared toy options of each command, as flags (the YAML keys of its kind); the
#: controller is the command's argument, not a flag.
TINY_POLICY = POLICY | {"test": 3, "eval_horizon": 0.2}
TINY_COLEARN = {key: value for key, value in COLEARN.items() if key != "controller"}
TINY_COLEARN |= {"iters": 1, "warmup_epochs": 1, "refit_epochs": 1, "model_hidden": 4}
TINY_FIT = FIT | {"eval_horizon": 0.2}  # 21 rollout-error points at dt = 0.01


def flags(options: dict[str, object]) -> list[str]:
    """``--key value`` per option (``--key``/``--no-key`` for a bool, a list spread)."""
    words: list[str] = []
    for key, value in options.items():
        if isinstance(value, bool):
            words.append(f"--{key}" if value else f"--no-{key}")
        elif isinstance(value, list):
            words += [f"--{key}", *map(str, value)]
        else:
            words += [f"--{key}", str(value)]
    return words


def succeeded(*args: str, env: dict[str, str] | None = None) -> CliResult:
    """``phbench ARGS`` in this process (``env`` set on top), asserted to exit 0."""
    result = run_cli(*args, env=env)
    assert result.returncode == 0, result.stderr
    return result


def commands() -> dict[str, str]:
    """command -> experiment kind, for every kind that declares a command."""
    return {get_kind(k).command: k for k in kind_names() if get_kind(k).command is not None}


def test_every_built_in_kind_has_its_command() -> None:
    assert commands() == {
        "simulate": "simulate",
        "fit-model": "fit",
        "train-policy": "policy",
        "colearn": "colearn",
    }


@pytest.mark.parametrize("command", ["simulate", "fit-model", "train-policy", "colearn"])
def test_the_flags_are_the_yaml_keys_of_the_kind(command: str) -> None:
    """Every option of the kind's model is a flag of the command under its YAML name, and
    the command has no other flag than those and the run's common arguments."""
    parser = build_parser()
    subparser = parser._subparsers._group_actions[0].choices[command]  # type: ignore[union-attr]
    model = get_kind(commands()[command]).options
    optional = {name for name, field in model.model_fields.items() if not field.is_required()}
    required = {name for name, field in model.model_fields.items() if field.is_required()}
    spelled = {
        option.lstrip("-")
        for action in subparser._actions
        for option in action.option_strings
        if not option.startswith("--no-") and option != "-h"
    }
    positionals = {action.dest for action in subparser._actions if not action.option_strings}
    common = {"help", "task", "param", "backend", "dtype", "device", "seed", "results", "name"}
    assert optional <= spelled
    assert {word.replace("-", "_") for word in spelled} == optional | common
    assert positionals == {"system"} | required


def test_train_policy_is_a_sweep_of_one_run(tmp_path: Path) -> None:
    command = tmp_path / "command"
    succeeded(
        "train-policy", "torsional", "pd_plus", *flags(TINY_POLICY), "--results", str(command)
    )
    config = {
        "name": "train-policy",
        "experiment": {"kind": "policy"},
        "base": {
            "system": {"name": "torsional"},
            "task": "swingup",
            "options": TINY_POLICY | {"controller": "pd_plus"},
        },
    }
    path = tmp_path / "one-run.yaml"
    path.write_text(yaml.safe_dump(config))
    swept = tmp_path / "sweep"
    succeeded("sweep", str(path), "--results", str(swept))
    ids = [
        sorted(p.name for p in (root / "train-policy" / "runs").iterdir())
        for root in (command, swept)
    ]
    assert ids[0] == ids[1] and len(ids[0]) == 1
    assert_same_tables(results.load(command / "train-policy"), results.load(swept / "train-policy"))


def test_colearn_and_fit_model_store_their_tables(tmp_path: Path) -> None:
    succeeded("colearn", "torsional", "pd_plus", *flags(TINY_COLEARN), "--results", str(tmp_path))
    tables = results.load(tmp_path / "colearn")
    assert tables["iterations"]["phase"].tolist() == ["warmup", "theta", "phi"]
    assert {"policy", "model"} <= set(tables["parameters"]["component"])
    succeeded("fit-model", "torsional", *flags(TINY_FIT), "--results", str(tmp_path))
    tables = results.load(tmp_path / "fit-model")
    assert len(tables["rollout_error"]) == 21 and {"err_mean", "plain_mean"} <= set(
        tables["rollout_error"]
    )
    assert set(tables["component_error"]["component"]) == {
        "mass_inv",
        "grad_potential",
        "input_matrix",
        "damping",
    }


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["fit-model", "torsional", "--epochs", "0"], "phbench fit-model: --epochs: "),
        (["train-policy", "torsional", "oes", "--task", "nope"], "--task: system 'torsional'"),
        (["train-policy", "torsional", "oess"], "CONTROLLER: unknown controller 'oess'"),
        (["colearn", "torsional", "pd_plus", "--mix", "2"], "phbench colearn: --mix: "),
        (["simulate", "planar", "--name", "../out"], "phbench simulate: --name: "),
        (["simulate", "planar", "--backend", "numpyish"], "--backend: unknown backend"),
    ],
)
def test_bad_values_are_one_line_errors_naming_the_key(
    args: list[str], named: str, tmp_path: Path
) -> None:
    result = run_cli(*args, "--results", str(tmp_path))
    assert result.returncode == 2
    err = result.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and named in err[0], err
    assert not list(tmp_path.rglob("complete.json"))  # refused before anything ran


def test_runs_report_their_phases_and_steps(tmp_path: Path) -> None:
    """Every step of the loops is a line at interval 0 (PHBENCH_PROGRESS_S), labelled with
    the run; a phase ends with its own line."""
    every_step = {"PHBENCH_PROGRESS_S": "0"}
    policy = {**TINY_POLICY, "iters": 3}
    results_at = ("--results", str(tmp_path))
    trained = succeeded(
        "train-policy", "torsional", "pd_plus", *flags(policy), *results_at, env=every_step
    )
    fitted = succeeded("fit-model", "torsional", *flags(TINY_FIT), *results_at, env=every_step)
    err = trained.stderr + fitted.stderr
    [policy_id] = [p.name for p in (tmp_path / "train-policy" / "runs").iterdir()]
    steps = [line for line in err.splitlines() if f"run {policy_id} seed=0 phase 1/1 step" in line]
    assert [line.split(" step ")[1].split()[0] for line in steps] == ["1/3", "2/3", "3/3"]
    [phase] = [line for line in err.splitlines() if line.startswith(f"run {policy_id} seed=0 phi")]
    assert "loss" in phase and "[0/0]" not in phase and "left" not in phase  # one phase, done
    epochs = [line for line in err.splitlines() if "phase 1/1 step" in line and "/2 loss" in line]
    assert [line.split(" step ")[1].split()[0] for line in epochs] == ["1/2", "2/2"]
