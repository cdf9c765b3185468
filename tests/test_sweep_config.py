"""Sweep configs: one-line errors for broken files, expansion counts, stable run ids."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from cli_runner import run_cli

from phbench.errors import PhbenchError
from phbench.sweep.config import load_config, parse_config
from phbench.sweep.expand import expand
from phbench.sweep.spec import RUN_ID_LENGTH

TESTS = Path(__file__).parent
BROKEN = sorted((TESTS / "configs" / "broken").glob("*.yaml"))
BASE = {"system": {"name": "planar"}, "options": {"horizon": 0.1, "dt": 0.05}}


def expected_message(path: Path) -> str:
    """The first line of every broken config reads ``# expect: <part of the message>``."""
    return path.read_text().splitlines()[0].removeprefix("# expect: ")


def test_the_corpus_is_large() -> None:
    assert len(BROKEN) >= 20


@pytest.mark.parametrize("path", BROKEN, ids=lambda path: path.stem)
def test_broken_config_is_one_line_naming_the_key(path: Path, tmp_path: Path) -> None:
    result = run_cli("sweep", str(path), "--workers", "1", cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"error: {path}"), lines[0]
    assert expected_message(path) in lines[0]
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("name", ["yaml-syntax", "unknown-option", "negative-horizon-swept"])
def test_broken_config_exits_2_without_traceback(name: str, tmp_path: Path) -> None:
    path = TESTS / "configs" / "broken" / f"{name}.yaml"
    result = run_cli("sweep", str(path), cwd=tmp_path)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.count("\n") == 1 and expected_message(path) in result.stderr


def test_missing_file_is_one_line(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.yaml"
    result = run_cli("validate", str(missing))
    assert result.returncode == 2
    assert result.stderr.strip() == f"error: {missing}: no such config file"


def config(sweep: dict | None = None, **base: object) -> dict:
    return {"name": "t", "base": {**BASE, **base}, "sweep": sweep or {}}


def runs_of(data: dict) -> list:
    return expand(parse_config(data, "t.yaml"), "t.yaml")


def test_grid_zip_random_and_seeds_multiply() -> None:
    sweep = {
        "grid": {"base.system.parameters.mass": [0.5, 1.0, 1.5], "base.options.dt": [0.05, 0.1]},
        "zip": [{"base.options.u": [0.0, 0.5], "base.task": ["swingup", "regulation"]}],
        "random": {
            "n": 4,
            "seed": 3,
            "params": {
                "base.system.parameters.length": {"distribution": "uniform", "low": 0.5, "high": 2},
                "base.system.parameters.gain": {
                    "distribution": "loguniform",
                    "low": 0.1,
                    "high": 1,
                },
                "base.options.method": {"distribution": "choice", "values": ["rk4", "dopri5"]},
            },
        },
        "seeds": [0, 1],
    }
    runs = runs_of(config(sweep))
    assert len(runs) == 3 * 2 * 2 * 4 * 2
    assert len({run.run_id for run in runs}) == len(runs)
    zipped = {(run.spec["experiment"]["options"]["u"], run.spec["task"]) for run in runs}
    assert zipped == {(0.0, "swingup"), (0.5, "regulation")}
    lengths = {run.spec["system"]["parameters"]["length"] for run in runs}
    assert len(lengths) == 4 and all(0.5 <= value <= 2 for value in lengths)
    assert set(runs[0].swept) == {
        "system.parameters.mass",
        "experiment.options.dt",
        "experiment.options.u",
        "task",
        "system.parameters.length",
        "system.parameters.gain",
        "experiment.options.method",
        "seed",
    }


def test_run_ids_are_stable_and_content_addressed() -> None:
    data = config({"grid": {"base.system.parameters.mass": [0.5, 1.0]}, "seeds": [0, 1]})
    first, again = runs_of(data), runs_of(data)
    assert [run.run_id for run in first] == [run.run_id for run in again]
    assert all(len(run.run_id) == RUN_ID_LENGTH for run in first)
    # The same resolved content written differently (defaults spelled out) gives the same id.
    explicit = config(
        {"grid": {"base.system.parameters.mass": [0.5, 1.0]}, "seeds": [0, 1]},
        backend={"name": "torch", "dtype": "float64", "device": "cpu"},
        task="swingup",
    )
    assert [run.run_id for run in runs_of(explicit)] == [run.run_id for run in first]
    changed = runs_of(config({"grid": {"base.system.parameters.mass": [0.5, 1.25]}}))
    assert changed[1].run_id not in {run.run_id for run in first}


def test_sampled_parameters_follow_the_seed() -> None:
    data = config({"seeds": [0, 1]}, system={"name": "planar", "parameters": "sample"})
    first, again = runs_of(data), runs_of(data)
    assert [run.spec for run in first] == [run.spec for run in again]
    masses = [run.spec["system"]["parameters"]["mass"] for run in first]
    assert masses[0] != masses[1] and all(0 <= mass <= 2 for mass in masses)
    assert first[0].spec["system"]["parameters"]["gravity"] == 9.81


def test_identical_runs_are_merged() -> None:
    assert len(runs_of(config({"grid": {"base.options.u": [0.0, 0.0, 1.0]}}))) == 2


def test_shipped_example_validates(tmp_path: Path) -> None:
    path = TESTS.parent / "configs" / "quick-simulate.yaml"
    runs = expand(load_config(path), str(path))
    assert len(runs) == 8
    result = run_cli("sweep", str(path), "--dry-run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    listed = [line.split()[0] for line in result.stdout.splitlines()[:-1]]
    assert listed == [run.run_id for run in runs]
    assert not (tmp_path / "results").exists()


def test_output_stays_in_the_results_folder(tmp_path: Path) -> None:
    inside = parse_config({"name": "a", "output": "group/a", "base": BASE}, "t.yaml")
    assert inside.output_folder("t.yaml", tmp_path) == (tmp_path / "group" / "a").resolve()
    for escape in ("..", "../b", "group/../../b", str(tmp_path.parent / "b")):
        data = yaml.safe_load(f"name: a\noutput: {escape!r}\nbase: {BASE}")
        with pytest.raises(PhbenchError, match="outside the results folder"):
            parse_config(data, "t.yaml").output_folder("t.yaml", tmp_path)
