"""The performance suite on the benchmark harness, without running a benchmark: the suite's
arguments parse with each benchmark's own parser, the cases per library, the record files'
names, the combined table read back from the records, one-line argument errors, and the
harness's shared measurements (timings, memory, JAX's compilations, a timed sweep)."""

from __future__ import annotations

import csv
import importlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import rollout_throughput, suite
from benchmarks.harness import (
    Timestamped,
    Timing,
    jax_event_seconds,
    library_cases,
    markdown_table,
    provenance,
    rss_mb,
    start,
    time_repeats,
    timed_sweep,
    write_record,
)
from benchmarks.roofline import PRODUCTS
from benchmarks.sweep_throughput import small_sweep
from phbench.sweep.executors import InProcess


@pytest.mark.parametrize("module", list(suite.ARGUMENTS))
def test_the_suite_s_arguments_are_each_benchmark_s(module: str) -> None:
    """Both the full and the ``--quick`` arguments parse (a renamed flag would exit 2)."""
    parser = importlib.import_module(f"benchmarks.{module}").parser()
    for arguments in suite.ARGUMENTS[module]:
        args = parser.parse_args([*arguments.split(), "--tag", "t", "--out", "x"])
        assert (args.tag, args.out) == ("t", Path("x"))


def test_jax_cases_split_shards_and_torch_cases_take_thread_counts() -> None:
    assert library_cases("jax", [1, 2], [1, 2]) == [(1, ""), (2, "")]
    assert library_cases("torch", [1, 2], [1, 2]) == [(1, 1), (1, 2)]
    assert library_cases("numpy", [1, 2], [1, 2]) == [(1, "")]


def test_a_record_s_name_keeps_a_dotted_host_whole(tmp_path: Path) -> None:
    """``.csv`` and ``.md`` are added to the stem, not swapped in for its last dotted part."""
    stem = tmp_path / "roofline-2026-12-25-node.example"
    write_record(stem, "Roofline", provenance(), [{"a": 1}], ["a"], "- notes")
    assert sorted(path.name for path in tmp_path.iterdir()) == [
        "roofline-2026-12-25-node.example.csv", "roofline-2026-12-25-node.example.md"
    ]  # fmt: skip


def test_the_suite_reads_today_s_tagged_records_back_into_its_columns(tmp_path: Path) -> None:
    """A roofline record of the same tag becomes one suite row: its provenance, the case
    label and the note; numbers keep their full text in the CSV and show 4 digits in the
    table."""
    run = start(suite.parser(), ["--out", str(tmp_path), "--tag", "t"])
    measured = {"library": "torch", "torch_threads": 1, "dtype": "float32",
                "product": "forward", "batch": 8, "k": 64, "n": 64, "repeats": 2,
                "median_s": 0.000123456789, "min_s": 0.0001, "gflops": 12.3456789}  # fmt: skip
    run.write("roofline", "Roofline", [measured], list(measured))
    assert (tmp_path / f"roofline-t-{run.machine['date']}-{run.machine['host']}.csv").is_file()
    [row] = suite.collected_rows(run)
    assert row["benchmark"] == "roofline" and row["host"] == run.machine["host"]
    assert row["case"] == "product=forward, k=64, n=64, torch_threads=1"
    assert (row["median_s"], row["note"], row["batch"]) == (0.000123456789, "12.35 GFLOP/s", "8")
    table = write_record(tmp_path / "suite", "Suite", run.machine, [row], suite.COLUMNS, "")
    assert "| 0.0001235 |" in table
    with (tmp_path / "suite.csv").open() as handle:
        [written] = list(csv.DictReader(handle))
    assert written["median_s"] == "0.000123456789"


def test_a_count_that_is_not_positive_is_a_one_line_error(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match=r"^error: --batches 0: must be positive$"):
        rollout_throughput.main(["--batches", "256", "0", "--out", str(tmp_path)])


def test_the_suite_s_own_record_is_named_by_its_tag_the_date_and_the_host(
    tmp_path: Path,
) -> None:
    """No benchmark name in front: ``[<tag>-]<date>-<host>``, the host made filename-safe."""
    tagged = start(suite.parser(), ["--out", str(tmp_path), "--tag", "t"])
    tagged.machine |= {"date": "2026-12-25", "host": "a b/c"}
    assert tagged.stem("") == tmp_path / "t-2026-12-25-a_b_c"
    assert tagged.stem("roofline") == tmp_path / "roofline-t-2026-12-25-a_b_c"
    untagged = start(suite.parser(), ["--out", str(tmp_path)])
    untagged.machine |= {"date": "2026-12-25", "host": "vm"}
    assert untagged.stem("") == tmp_path / "2026-12-25-vm"


def test_a_timing_is_the_count_median_least_and_most_of_its_seconds() -> None:
    assert Timing.of([3.0, 1.0, 2.0, 10.0]) == Timing(4, 2.5, 1.0, 10.0)
    assert time_repeats(lambda: None, 5, budget_s=0.0).repeats == 3  # at least 3
    assert time_repeats(lambda: None, 2, budget_s=0.0).repeats == 2


def test_a_markdown_table_shows_the_columns_of_each_row_at_4_digits() -> None:
    table = markdown_table(["a", "b"], [{"b": 1 / 3, "a": "x", "c": 5}])
    assert table.splitlines() == ["| a | b |", "|:---|---:|", "| x | 0.3333 |"]


def test_resident_memory_is_read_for_a_live_process_and_zero_for_a_gone_one() -> None:
    command = [sys.executable, "-c", "import os; print(os.getpid())"]
    child = subprocess.run(command, capture_output=True, text=True, check=True)
    assert rss_mb(os.getpid()) > 1.0
    assert rss_mb(int(child.stdout)) == 0.0


def test_jax_s_compilations_and_traces_are_timed_from_the_listener_s_start() -> None:
    jax = pytest.importorskip("jax")
    seconds = jax_event_seconds()
    assert seconds == {"compile": [], "trace": []}
    jax.jit(lambda x: x * 3.0 + 1.0)(np.ones(7)).block_until_ready()
    assert len(seconds["compile"]) >= 1 and len(seconds["trace"]) >= 1
    assert all(value >= 0 for values in seconds.values() for value in values)


def test_a_timed_sweep_reads_back_no_table_the_tables_asked_or_all() -> None:
    """Two tiny simulate runs in this process, each one's end timed after the sweep's start."""
    sweeps = []
    for tables in ((), ["runs"], None):
        executor = Timestamped(InProcess())
        sweeps.append((timed_sweep(small_sweep(2, 0.02), executor, tables), executor))
    (nothing, _), (runs, _), (every, executor) = sweeps
    assert (nothing.counts["ok"], nothing.tables) == (2, {})
    assert set(runs.tables) == {"runs"} and len(runs.tables["runs"]) == 2
    assert "runs" in every.tables and len(every.tables) > 1
    assert every.started < executor.finished_at[0] <= executor.finished_at[1]
    assert every.seconds >= executor.finished_at[1] - every.started


@pytest.mark.parametrize("product", list(PRODUCTS))
def test_roofline_products_are_the_layer_s_training_products(product: str) -> None:
    """forward x W, input-gradient dy W^T, weight-gradient x^T dy, on numpy operands of the
    shapes ``PRODUCTS`` gives for B = 5 and a (3, 2) layer; each is 2 B k n FLOPs."""
    rng = np.random.default_rng(0)
    batch, k, n = 5, 3, 2
    x, w, dy = rng.normal(size=(batch, k)), rng.normal(size=(k, n)), rng.normal(size=(batch, n))
    operands = {"forward": (x, w), "input-gradient": (dy, w), "weight-gradient": (x, dy)}
    expected = {"forward": x @ w, "input-gradient": dy @ w.T, "weight-gradient": x.T @ dy}
    left, right = operands[product]
    assert PRODUCTS[product].shapes(batch, k, n) == (left.shape, right.shape)
    np.testing.assert_allclose(PRODUCTS[product].apply(left, right), expected[product])
