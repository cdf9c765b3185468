"""The performance suite: every benchmark in one command, one combined table.

Each benchmark of ``ARGUMENTS`` runs in its own process (its torch threads, XLA flags and
peak memory stay its own) with ``OMP_NUM_THREADS=1`` and writes its record; then today's
record of every benchmark in the folder is read back into ``[<tag>-]<date>-<host>.csv`` and
``.md``: one row per case, its provenance and ``COLUMNS`` (by its entry in ``ADAPTERS``).
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from benchmarks.harness import PACKAGES, Invocation, benchmark_parser, cell_text, start

Row = Mapping[str, str]

#: Benchmark module -> (arguments of the full run, arguments of ``--quick``).
ARGUMENTS: dict[str, tuple[str, str]] = {
    "roofline": ("", "--batches 8 --repeats 2 --threads 1"),
    "model_epoch": ("--batches 256 1024 --shards 1 --threads 1 2",
                    "--backends torch --dtypes float32 --losses derivative --epochs 1 "
                    "--trajectories 20 --shards 1"),
    "policy_step": ("", "--backends torch --batches 2 --steps 1 --shards 1"),
    "peer_problem": ("", "--implementations phbench-torch --gradients backprop --threads 1 "
                         "--batch 4 --steps 2 --shards 1"),
    "end_to_end": ("", "--backend torch --model-hidden 4 --batch 2 --iters 1 --rounds 1 "
                       "--warmup-states 2 --test 2 --shards 1"),
    "sweep_throughput": ("", "--runs 3 --horizon 0.1 --repeats 1 --spin 1000"),
    "parameter_sweep": ("", "--runs 3 --before-runs 2 --plants 8 --alone 2"),
}  # fmt: skip
#: Benchmark module -> the name of the records it writes.
FILE_NAMES = {module: module.replace("_", "-") for module in ARGUMENTS}
COLUMNS = (
    "benchmark", "case", "backend", "dtype", "batch", "repeats", "median_s", "min_s", "max_s",
    "bound_s", "ratio", "note",
)  # fmt: skip


def cell(text: str) -> float | str:
    """A cell read back from a record: the float it spells where its text is that float's
    own (the CSV keeps the text, the table shows 4 digits), else the text."""
    try:
        value = float(text)
    except ValueError:
        return text
    return value if repr(value) == text else text


def number(text: str) -> str:
    """A number of a record at 4 significant digits (other text unchanged)."""
    return cell_text(cell(text))


def roofline(row: Row) -> dict[str, str]:
    return {
        "case": ", ".join(f"{key}={row[key]}" for key in ("product", "k", "n", "torch_threads")
                          if row[key] != ""),
        "backend": row["library"],
        "note": f"{number(row['gflops'])} GFLOP/s",
    }  # fmt: skip


def model_epoch(row: Row) -> dict[str, str]:
    threads = f", {row['torch_threads']} thread(s)" if row.get("torch_threads") else ""
    return {
        "case": f"{row['loss']} loss, {row['steps']} steps, shards {row['shards']}{threads}",
        "median_s": row["epoch_median_s"], "min_s": row["epoch_min_s"],
        "max_s": row.get("epoch_max_s", ""),
    }  # fmt: skip


def policy_step(row: Row) -> dict[str, str]:
    return {
        "case": f"oes, {row['gradient']}, shards {row['shards']}", "dtype": "float32",
        "median_s": row["median_step_s"], "min_s": row.get("min_step_s", ""),
        "max_s": row.get("max_step_s", ""), "note": f"first step {number(row['first_step_s'])} s",
    }  # fmt: skip


def peer_problem(row: Row) -> dict[str, str]:
    threads = f", {row['torch_threads']} thread(s)" if row["torch_threads"] else ""
    return {
        "case": f"{row['implementation']}, {row['gradient']}{threads}, shards {row['shards']}",
        "backend": "jax" if row["implementation"] == "phbench-jax" else "torch",
        "note": f"{number(row['vs_torchdyn'])} x torchdyn" if row["vs_torchdyn"] else "",
    }


def end_to_end(row: Row) -> dict[str, str]:
    return {
        "case": f"colearn {row['system']} {row['controller']}, {row['policy_steps']} policy "
        f"steps x {row['rounds']}, model width {row['model_hidden']}, shards {row['shards']}",
        "note": f"peak RSS {number(row['peak_rss_mb'])} MiB, success {row['success_rate']}",
    }


def sweep_throughput(row: Row) -> dict[str, str]:
    return {
        "case": f"{row['workers']} worker(s), {row['runs']} runs, round {row['repeat']}",
        "backend": "torch", "dtype": "float64", "batch": "4",
        "note": f"steady speedup {number(row['steady_speedup'])}, total "
        f"{number(row['total_speedup'])}, machine ceiling {number(row['machine_scaling'])}",
    }  # fmt: skip


def parameter_sweep(row: Row) -> dict[str, str]:
    """median_s: seconds per plant-episode of the plant batch, per run of the sweeps."""
    if row["plant_episodes_per_s"]:
        seconds = 1 / float(row["plant_episodes_per_s"])
        note = f"{number(row['plant_episodes_per_s'])} plant-episodes/s"
    else:
        seconds = 60 / float(row["steady_runs_per_min"])
        note = (
            f"{number(row['steady_runs_per_min'])} runs/min, {row['compiles']} compiles, "
            f"RSS growth {number(row['rss_growth'])}"
        )
    return {
        "case": f"{row['case']}, {row['runs']} runs", "backend": "jax", "dtype": "float64",
        "median_s": str(seconds), "ratio": row["speedup"], "note": note,
    }  # fmt: skip


#: Benchmark module -> its row in the suite's columns (those it leaves are its own, or "").
ADAPTERS: dict[str, Callable[[Row], dict[str, str]]] = {
    adapter.__name__: adapter
    for adapter in (roofline, model_epoch, policy_step, peer_problem, end_to_end,
                    sweep_throughput, parameter_sweep)
}  # fmt: skip


def suite_row(module: str, row: Row, provenance_keys: Sequence[str]) -> dict[str, float | str]:
    """A benchmark's CSV row in the suite's columns (its provenance columns first)."""
    machine = {key: row[key] for key in provenance_keys if key in row}
    common = {column: row.get(column, "") for column in COLUMNS}
    suite = machine | common | {"benchmark": FILE_NAMES[module]} | ADAPTERS[module](row)
    return {key: cell(value) for key, value in suite.items()}


def run_benchmark(module: str, arguments: Sequence[str], out: Path) -> float:
    """``python -m benchmarks.<module> arguments --out out``; returns its wall seconds."""
    command = [sys.executable, "-m", f"benchmarks.{module}", *arguments, "--out", str(out)]
    print(f"== {' '.join(command[2:])}", flush=True)
    start_s = time.perf_counter()
    environment = os.environ | {"OMP_NUM_THREADS": "1"}
    code = subprocess.run(command, env=environment, stdout=subprocess.DEVNULL).returncode
    if code:
        raise SystemExit(f"error: benchmarks.{module} exited with status {code}")
    return time.perf_counter() - start_s


def collected_rows(run: Invocation) -> list[dict[str, float | str]]:
    """The suite's rows of today's record of every benchmark in the folder, rerun or not."""
    rows = []
    for module in ARGUMENTS:
        stem = run.stem(FILE_NAMES[module])
        path = stem.with_name(f"{stem.name}.csv")
        if path.is_file():
            with path.open(newline="") as handle:
                rows += [
                    suite_row(module, row, list(run.machine)) for row in csv.DictReader(handle)
                ]
    return rows


def parser() -> argparse.ArgumentParser:
    """The suite's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.suite")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    parser.add_argument("--only", nargs="+", choices=list(ARGUMENTS), default=list(ARGUMENTS))
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    args = run.args
    passed = [*(["--tag", args.tag] if args.tag else []), *(f"--note={n}" for n in args.note)]
    seconds = {}
    for module in args.only:
        arguments = ARGUMENTS[module][1 if args.quick else 0].split()
        seconds[module] = run_benchmark(module, [*arguments, *passed], args.out)
    durations = ", ".join(f"{module} {value:.0f} s" for module, value in seconds.items())
    run.write(
        "", "Performance suite", collected_rows(run), COLUMNS,
        f"wall time per benchmark: {durations}",
        f"every row's own provenance (machine, load, versions of {', '.join(PACKAGES)}) is in "
        "the CSV; each benchmark's file beside this one describes its columns",
    )  # fmt: skip


if __name__ == "__main__":
    main()
