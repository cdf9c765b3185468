"""The standard suite and its leaderboard: the suite's rules, the normalised score, the
probability of improvement, the performance profile, the stratified bootstrap, and runs
taken from other folders instead of computed (``phbench sweep --reuse``)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tiny_stores
import yaml
from benchmark_runs import run_module
from cli_runner import run_cli
from tiny_options import POLICY

from phbench.errors import PhbenchError
from phbench.report.generated import render
from phbench.report.leaderboard import (
    ScoreMatrix,
    improvement,
    normalised,
    profile,
    reference_efforts,
    resampled,
    score_matrix,
)
from phbench.sweep.config import load_config, parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.expand import expand
from phbench.sweep.reuse import reuse_runs
from phbench.sweep.runner import run_sweep
from phbench.sweep.store import MARKER, Store
from phbench.sweep.suite import load_suite

REPO = Path(__file__).parents[1]
TOY_TASKS = {"one": "torsional", "two": "planar"}  # task name -> plant
SUITE = REPO / "configs" / "suite" / "v1"


def scores(rows: list[tuple[str, str, int, float, bool]]) -> pd.DataFrame:
    """A scores frame of (task, controller, seed, effort, reached) rows, paradigm exact."""
    frame = pd.DataFrame(rows, columns=["task", "controller", "seed", "effort", "reached"])
    return frame.assign(paradigm="exact")


def test_a_run_at_the_success_level_scores_the_reference_effort_over_its_own() -> None:
    frame = scores(
        [
            ("a", "pd_plus", 0, 2.0, True),
            ("a", "oes", 0, 4.0, True),
            ("a", "mine", 0, 1.5, True),
            ("a", "mine", 1, 0.1, False),
            ("b", "pd_plus", 0, 5.0, False),
            ("b", "mine", 0, 1.0, True),
        ]
    )
    reference = reference_efforts(frame, ("pd_plus", "oes"))
    assert reference[("a", "exact")] == 3.0  # the median of the baselines that reach it
    assert np.isnan(reference[("b", "exact")])  # no baseline reaches it: no reference
    scored = normalised(frame, reference)["score"].to_numpy()
    assert scored[:4] == pytest.approx([1.5, 0.75, 2.0, 0.0])  # a failure scores 0
    assert np.isnan(scored[4:]).all()  # a task without a reference is left out


def test_the_score_matrix_names_a_missing_run() -> None:
    frame = normalised(
        scores([("a", "oes", 0, 1.0, True), ("a", "oes", 1, 1.0, True), ("a", "x", 0, 1.0, True)]),
        pd.Series({("a", "exact"): 1.0}),
    )
    with pytest.raises(PhbenchError, match="a, exact: no run of controller x for seed 1"):
        score_matrix(frame, ["oes", "x"])


def test_the_probability_of_improvement_counts_seed_pairs_per_task_then_averages() -> None:
    x = np.array([[2.0, 2.0], [1.0, 3.0]])  # 2 tasks x 2 seeds
    y = np.array([[1.0, 1.0], [2.0, 2.0]])
    # task 0: x wins all 4 pairs; task 1: 1.0 loses both, 3.0 wins both -> 1/2
    assert improvement(x, y) == pytest.approx(0.75)
    assert improvement(x, x) == pytest.approx(0.5)  # ties count 1/2
    assert improvement(y, x) == pytest.approx(0.25)


def test_the_performance_profile_at_zero_is_the_fraction_of_runs_that_do_the_task() -> None:
    values = np.array([[0.0, 0.5], [1.5, 3.0]])
    taus = np.array([0.0, 1.0, 2.0])
    assert profile(values, taus) == pytest.approx([0.75, 0.5, 0.25])


def test_the_bootstrap_draws_tasks_then_seeds_within_them_the_same_for_every_controller() -> None:
    code = 10.0 * np.arange(4)[:, None] + np.arange(3)[None, :]  # task * 10 + seed
    matrix = ScoreMatrix(["a", "b"], list("wxyz"), [0, 1, 2], np.stack([code, code]))
    samples = resampled(matrix, resamples=200, seed=0)
    assert samples.shape == (2, 200, 4, 3)
    assert (samples[0] == samples[1]).all()  # paired: one draw for every controller
    tasks = samples[0] // 10
    assert (tasks == tasks[..., :1]).all()  # the seeds of one drawn slot are one task's
    assert len(np.unique(tasks)) == 4 and len(np.unique(samples[0] % 10)) == 3


def test_the_shipped_suite_has_four_tasks_on_the_same_seeds_and_shares_the_archives_runs() -> None:
    suite = load_suite(SUITE)
    assert suite.version == 1 and suite.baselines == ("oes", "pd_plus", "eb_pbc", "neural")
    assert [task.name for task in suite.tasks] == [
        "torsional-swingup",
        "planar-swingup",
        "planar-regulation",
        "two_link-swingup",
    ]
    assert suite.seeds == [0, 1, 2]
    shared = {
        "torsional-swingup": ("configs/models-torsional.yaml", 12),
        "planar-swingup": ("configs/paper/planar-swingup.yaml", 3),
        "planar-regulation": ("configs/paper/planar-regulation.yaml", 3),
        "two_link-swingup": ("configs/paper/two_link-paradigms.yaml", 12),
    }
    for task in suite.tasks:
        path, count = shared[task.name]
        archived = {run.run_id for run in expand(load_config(REPO / path), path)}
        assert len({run.run_id for run in task.runs(suite.baselines)} & archived) == count


def write_suite(folder: Path, tasks: dict[str, dict], manifest: dict | None = None) -> Path:
    """A suite folder of task configs ``tasks`` (name -> config) and its manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, config in tasks.items():
        (folder / f"{name}.yaml").write_text(yaml.safe_dump(config))
    entries = [{"config": f"{name}.yaml", "title": name} for name in tasks]
    default = {"suite": 1, "baselines": ["pd_plus", "eb_pbc"], "tasks": entries}
    (folder / "suite.yaml").write_text(yaml.safe_dump(manifest or default))
    return folder


def tiny_task(name: str, system: str, seeds: list[int]) -> dict:
    """A suite task of toy size: both gain controllers on the exact plant, torch float64."""
    return {
        "name": name,
        "output": f"suite-v1/{name}",
        "experiment": {"kind": "colearn"},
        "base": {
            "system": {"name": system},
            "task": "regulation",
            "backend": {"name": "torch", "dtype": "float64"},
            "options": POLICY | {"paradigm": "exact"},
        },
        "sweep": {"grid": {"base.options.controller": ["pd_plus", "eb_pbc"]}, "seeds": seeds},
    }


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda t: t["sweep"].pop("grid"), "sweep.grid.base.options.controller: expected"),
        (lambda t: t.update(output="elsewhere"), "output: expected 'suite-v1/one'"),
        (lambda t: t["sweep"].update(seeds=[5]), "sweep.seeds: expected the suite's seeds"),
    ],
    ids=["no controller axis", "output", "seeds"],
)
def test_a_task_that_breaks_the_suites_rules_is_a_one_line_error(
    tmp_path: Path, change, message: str
) -> None:
    first, second = tiny_task("one", "torsional", [0]), tiny_task("two", "planar", [0])
    change(second if message.startswith("sweep.seeds") else first)
    folder = write_suite(tmp_path / "suite", {"one": first, "two": second})
    result = run_cli("leaderboard", "--suite", str(folder))
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1
    assert message in result.stderr, result.stderr


def test_a_suite_manifest_with_an_unknown_key_or_no_manifest_is_a_one_line_error(
    tmp_path: Path,
) -> None:
    folder = write_suite(
        tmp_path / "suite",
        {"one": tiny_task("one", "torsional", [0])},
        {
            "suite": 1,
            "baselines": ["pd_plus"],
            "tasks": [{"config": "one.yaml", "title": "x"}],
            "x": 1,
        },
    )
    result = run_cli("leaderboard", "--suite", str(folder))
    assert result.returncode == 2 and "suite.yaml: x" in result.stderr, result.stderr
    result = run_cli("leaderboard", "--suite", str(tmp_path))
    assert result.stderr == f"error: {tmp_path}: no suite.yaml (not a suite folder)\n"


def test_missing_baseline_runs_are_an_error_that_names_the_command_that_makes_them(
    tmp_path: Path,
) -> None:
    """Every task folder with missing runs is named, on one line."""
    tasks = {name: tiny_task(name, "torsional", [0]) for name in ("one", "two")}
    folder = write_suite(tmp_path / "suite", tasks)
    result = run_cli("leaderboard", "--suite", str(folder), "--archive", str(tmp_path / "a"))
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1
    for name in tasks:
        assert f"suite-v1/{name}: 2 of 2 runs missing (phbench sweep" in result.stderr
        made = f"{name}.yaml --results {tmp_path / 'a'} --reuse {tmp_path / 'a'})"
        assert made in result.stderr, result.stderr


def test_an_html_folder_that_is_a_file_is_refused_before_anything_runs(tmp_path: Path) -> None:
    taken = tmp_path / "taken"
    taken.write_text("")
    result = run_cli("leaderboard", "--html", str(taken), "--suite", str(tmp_path / "none"))
    assert result.returncode == 2 and result.stderr.startswith("error: --html")
    assert len(result.stderr.splitlines()) == 1


def test_a_sweep_copies_the_runs_it_lacks_from_a_reuse_root_and_computes_none(
    tmp_path: Path,
) -> None:
    config = {"name": "one", **tiny_stores.CONFIGS["simulate"]}  # 2 seeds, any kind will do
    config["base"] = {"backend": tiny_stores.TORCH, **config["base"]}
    parsed = parse_config(config, "one.yaml")
    first = run_sweep(parsed, "one.yaml", InProcess(), tmp_path / "a", stream=io.StringIO())
    assert first.counts["ok"] == 2
    # a damaged copy is never taken: one run's table changed after its marker was written
    runs = sorted((first.folder / "runs").iterdir())
    damaged = runs[0] / "runs.parquet"
    damaged.write_bytes(damaged.read_bytes()[:-8])
    stream = io.StringIO()
    again = run_sweep(
        parsed, "one.yaml", InProcess(), tmp_path / "b", stream=stream, reuse=[tmp_path / "a"]
    )
    assert "1 runs copied from" in stream.getvalue()
    assert again.cached == 1 and again.counts["ok"] == 1  # the damaged one ran again
    store = Store(again.folder)
    assert set(store.finished()) == {path.name for path in runs}
    assert reuse_runs(store, [path.name for path in runs], [tmp_path / "a"]) == []
    assert (store.run_folder(runs[1].name) / MARKER).read_bytes() == (runs[1] / MARKER).read_bytes()


@pytest.mark.long
def test_a_new_plugin_controller_runs_only_its_own_suite_runs_and_a_rerun_runs_none(
    tmp_path: Path,
) -> None:
    """The leaderboard of a toy suite of two tasks: the baselines swept into an archive, then
    the steps of a third party as the benchmark ``benchmarks.diagnostics.new_controller``
    times them (``phbench new-plugin --kind controller``, pip install, ``phbench leaderboard
    --controller shaper``): its 2 x 2 runs only are computed and scored beside the
    baselines, the record holds each step and run, and a second call finds them finished."""
    tasks = {
        "one": tiny_task("one", "torsional", [0, 1]),
        "two": tiny_task("two", "planar", [0, 1]),
    }
    folder = write_suite(tmp_path / "suite", tasks)
    archive, work = tmp_path / "archive", tmp_path / "work"
    for name in tasks:
        path = folder / f"{name}.yaml"
        run_sweep(load_config(path), str(path), InProcess(), archive, stream=io.StringIO())
    run_module(
        "benchmarks.diagnostics.new_controller", *("--name", "shaper", "--work", str(work)),
        *("--suite", str(folder), "--archive", str(archive), "--workers", "1"),
        *("--out", str(tmp_path)),
    )  # fmt: skip
    [record] = tmp_path.glob("new-controller-suite-*.csv")
    rows = pd.read_csv(record)
    steps = rows[rows["step"] != "run"]
    assert list(steps["step"]) == ["new-plugin", "pip install", "leaderboard"]
    assert (steps["status"].astype(int) == 0).all() and (rows["seconds"] > 0).all()
    computed = rows[rows["step"] == "run"]
    assert sorted(zip(computed["task"], computed["seed"], strict=True)) == [
        ("one", 0), ("one", 1), ("two", 0), ("two", 1)
    ]  # fmt: skip
    assert set(computed["controller"]) == {"shaper"} and set(computed["status"]) == {"ok"}
    assert "runs of other controllers computed: none" in record.with_suffix(".md").read_text()
    results = work / "results"
    written = (results / "leaderboard" / "leaderboard.md").read_text()
    assert "Controllers: pd_plus, eb_pbc, shaper (baselines: pd_plus, eb_pbc), on 2 tasks" in (
        written
    )
    for task in ("one", "two"):
        table = written.split(f"### {task}, exact (`{task}`)")[1]
        assert all(f"| {name} | 2 |" in table for name in ("pd_plus", "eb_pbc", "shaper"))
    command = ["leaderboard", "--suite", str(folder), "--archive", str(archive)]
    command += ["--results", str(results), "--controller", "shaper", "--workers", "1"]
    again = run_cli(*command, site=work / "site")
    assert again.returncode == 0 and again.stdout.startswith(written)
    assert "2 already finished, 0 to run" in again.stderr, again.stderr
    # the docs block of the built-ins' leaderboard is what the command prints without it
    builtins = run_cli("leaderboard", "--suite", str(folder), "--archive", str(archive))
    block = render(f"leaderboard {folder.name} {archive.name}", tmp_path)
    assert builtins.returncode == 0 and builtins.stdout.startswith(block)


def test_the_commands_bootstrap_is_the_docs_blocks() -> None:
    """``phbench leaderboard`` and its docs block draw the same resamples by default."""
    from phbench.cli.main import build_parser
    from phbench.report.leaderboard_document import RESAMPLES

    assert build_parser().parse_args(["leaderboard"]).resamples == RESAMPLES
