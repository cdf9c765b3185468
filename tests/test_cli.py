"""The command line: help, list, simulate, and one-line errors for user mistakes."""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_runner import run_cli

from phbench.cli.main import COMMANDS, build_parser

#: The commands ``single_run`` adds, one per built-in experiment kind that declares one.
SINGLE_RUN_COMMANDS = {"simulate", "fit-model", "train-policy", "colearn"}
#: The console script installed beside this interpreter.
CONSOLE_SCRIPT = Path(sys.executable).with_name("phbench")
REPO = Path(__file__).parents[1]


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """A parser's sub-commands by name, in the order of its help (none: empty)."""
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return {name: sub for action in actions for name, sub in action.choices.items()}


def command_lines(parser: argparse.ArgumentParser) -> list[list[str]]:
    """Every command line that has a ``--help`` of its own, nested actions included
    (``["store", "check"]``), in the order of the help texts."""
    lines: list[list[str]] = []
    for name, sub in subcommands(parser).items():
        lines += [[name], *([name, *line] for line in command_lines(sub))]
    return lines


def test_every_command_module_adds_commands_and_the_single_run_ones_are_there() -> None:
    subparsers = argparse.ArgumentParser().add_subparsers()
    for module in COMMANDS:
        before = set(subparsers.choices)
        module.add_parser(subparsers)
        assert set(subparsers.choices) > before, module.__name__
    assert set(subparsers.choices) >= SINGLE_RUN_COMMANDS
    assert list(subparsers.choices) == list(subcommands(build_parser()))


def test_help_names_every_command() -> None:
    result = run_cli("--help")
    assert result.returncode == 0, result.stderr
    listed = re.findall(r"^ {4}(\S+)", result.stdout, flags=re.MULTILINE)
    assert listed == list(subcommands(build_parser()))


@pytest.mark.parametrize("line", command_lines(build_parser()), ids=" ".join)
def test_every_command_has_its_help(line: list[str]) -> None:
    result = run_cli(*line, "--help")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: phbench {' '.join(line)} "), result.stdout
    assert result.stderr == ""


def test_the_console_script_exits_2_with_one_line_for_a_user_error(tmp_path: Path) -> None:
    """The installed ``phbench`` script, in a process of its own: ``main``'s status is the
    interpreter's exit status, and a user error is one line without a traceback."""
    missing = tmp_path / "nowhere.yaml"
    result = subprocess.run(
        [str(CONSOLE_SCRIPT), "validate", str(missing)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2
    assert result.stderr == f"error: {missing}: no such config file\n"


def test_a_reader_that_leaves_early_ends_the_command_quietly() -> None:
    """``phbench sweep CONFIG --dry-run | head``: the pipe closed before the listing is
    written ends the command with 141 (128 + SIGPIPE, as a shell's tools do) and no
    traceback."""
    process = subprocess.Popen(
        [str(CONSOLE_SCRIPT), "sweep", "configs/paper-scale/swingup.yaml", "--dry-run"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()
    assert process.wait(timeout=300) == 141
    assert process.stderr.read() == ""


def test_list_shows_three_systems_and_two_backends() -> None:
    """The built-ins (an installed third-party plugin, e.g. examples/duffing, may join)."""
    rows = [line.split() for line in run_cli("list").stdout.splitlines()[1:]]
    rows = [row for row in rows if row[2] == "phbench"]
    assert sorted(row[1] for row in rows if row[0] == "system") == [
        "planar",
        "torsional",
        "two_link",
    ]
    assert sorted(row[1] for row in rows if row[0] == "backend") == ["jax", "torch"]
    kinds = ["colearn", "fit", "policy", "simulate"]
    assert sorted(row[1] for row in rows if row[0] == "experiment") == kinds


@pytest.mark.parametrize("backend", ["torch", "jax"])
def test_simulate_stores_one_run_with_its_trajectories(tmp_path: Path, backend: str) -> None:
    result = run_cli(
        *("simulate", "two_link", "--backend", backend, "--u", "0.5", "--horizon", "0.5"),
        *("--dt", "0.01", "--batch", "3", "--trajectories", "--results", str(tmp_path)),
    )
    assert result.returncode == 0, result.stderr
    assert "1 runs in" in result.stdout and "ok 1" in result.stdout
    [folder] = (tmp_path / "simulate" / "runs").iterdir()
    table = pd.read_parquet(folder / "trajectories.parquet")
    assert len(table) == 3 * 51
    assert {"trajectory", "t", "q1", "q2", "p1", "p2", "u1", "u2", "H"} <= set(table.columns)
    assert np.allclose(table["u1"], 0.5)
    first = table[table.trajectory == 0]
    assert first["t"].is_monotonic_increasing and first["t"].iloc[-1] == pytest.approx(0.5)
    assert len(pd.read_parquet(folder / "episodes.parquet")) == 3


def test_simulate_default_output_stays_in_results(tmp_path: Path) -> None:
    result = run_cli("simulate", "planar", "--horizon", "0.1", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list((tmp_path / "results" / "simulate" / "runs").glob("*/complete.json"))) == 1


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["simulate", "pendulum9"], "pendulum9"),
        (["simulate", "planar", "--backend", "numpyish"], "numpyish"),
        (["simulate", "planar", "--task", "hop"], "hop"),
        (["simulate", "planar", "--param", "mass=heavy"], "mass"),
        (["simulate", "planar", "--param", "colour=1"], "colour"),
        (["simulate", "planar", "--horizon", "-1"], "horizon"),
        (["simulate", "planar", "--horizon", "1", "--dt", "0.3"], "whole number"),
        (["simulate", "planar", "--batch", "0"], "batch"),
        (["simulate", "planar", "--name", "../outside"], "name"),
    ],
)
def test_user_errors_are_one_line_with_exit_code_2(
    args: list[str], names: str, tmp_path: Path
) -> None:
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and names in lines[0]
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "results").exists()


def test_new_plugin_offers_only_the_kinds_it_has_a_template_for(tmp_path: Path) -> None:
    """An experiment kind is a module of its own (docs/sweep.md), not a template: the
    command does not offer what it cannot write."""
    [kind] = [action for action in new_plugin_parser()._actions if action.dest == "kind"]
    assert kind.choices == ["system", "controller", "backend", "model"]
    assert "Adding an experiment kind" in kind.help
    result = run_cli("new-plugin", "rotor", "--kind", "experiment", cwd=tmp_path)
    assert result.returncode == 2 and "invalid choice: 'experiment'" in result.stderr
    assert not any(tmp_path.iterdir())


def new_plugin_parser() -> argparse.ArgumentParser:
    subparsers = build_parser()._subparsers._group_actions[0]  # type: ignore[union-attr]
    return subparsers.choices["new-plugin"]
