"""The performance suite: every benchmark in one command, one combined table.

Runs, each in its own process (so that torch threads, XLA flags and the peak memory of one
benchmark do not leak into the next), with ``OMP_NUM_THREADS=1``:

1. ``roofline``: achieved matmul GFLOP/s at the networks' shapes (the rate behind every
   bound below);
2. ``model_epoch``: one NeuralPH training epoch at the seed's sizes, derivative and rollout
   loss, per backend and dtype;
3. ``policy_step``: one ``oes`` policy step (torsional swing-up), batch 256 and 32, direct
   backprop and adjoint, per backend;
4. ``peer_problem``: the classic energy-shaping problem by phbench and, when installed, by
   torchdyn;
5. ``end_to_end``: one full torsional co-learning run, wall time and peak memory;
6. ``sweep_throughput``: small runs with 1 and 2 workers.

Each benchmark writes its own ``<benchmark>-<date>-<host>.{csv,md}``; the suite then reads
back today's file of every benchmark in the folder (``--only`` reruns some and keeps the
others' files) and writes ``<date>-<host>.csv`` and ``.md`` beside them: one row per
case with the machine and library versions (every provenance column), the benchmark, the
case, backend, dtype, batch, the median and spread (min, max) over the repeats, the time
bound from the in-run FLOP count and matmul rate, the ratio to it, and a note with the
benchmark's own headline figure (speedup, peak memory, ratio to torchdyn).

``--quick`` runs every benchmark at tiny sizes (seconds each: the test suite's smoke run;
its numbers mean nothing). Usage::

    python -m benchmarks.suite [--quick] [--only roofline peer_problem ...] [--out DIR]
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
from typing import Any

from benchmarks.common import (
    PACKAGES,
    cell_text,
    machine_summary,
    markdown_table,
    provenance,
    result_stem,
    write_csv,
    write_markdown,
)

Row = Mapping[str, str]

#: Benchmark module -> (arguments of the full run, arguments of ``--quick``).
ARGUMENTS: dict[str, tuple[str, str]] = {
    "roofline": ("", "--batches 8 --repeats 2 --threads 1"),
    "model_epoch": (
        "--batches 256 1024 --shards 1 --torch-threads 1 2",
        "--backends torch --dtypes float32 --losses derivative --epochs 1 --trajectories 20 "
        "--shards 1",
    ),
    "policy_step": ("", "--backends torch --batches 2 --steps 1 --shards 1"),
    "peer_problem": (
        "",
        "--implementations phbench-torch --gradients backprop --torch-threads 1 --batch 4 "
        "--steps 2 --shards 1",
    ),
    "end_to_end": (
        "",
        "--backend torch --model-hidden 4 --batch 2 --iters 1 --rounds 1 --warmup-states 2 "
        "--test 2 --shards 1",
    ),
    "sweep_throughput": ("", "--runs 3 --horizon 0.1 --repeats 1 --spin 1000"),
    "parameter_sweep": ("", "--runs 3 --before-runs 2 --plants 8 --alone 2"),
}
#: Benchmark module -> the name of the files it writes.
FILE_NAMES = {module: module.replace("_", "-") for module in ARGUMENTS}
COLUMNS = (
    "benchmark",
    "case",
    "backend",
    "dtype",
    "batch",
    "repeats",
    "median_s",
    "min_s",
    "max_s",
    "bound_s",
    "ratio",
    "note",
)


def fields(row: Row, *names: str) -> str:
    """``name=value`` of the given columns of a row, comma-separated (the case's label)."""
    return ", ".join(f"{name}={row[name]}" for name in names if row.get(name, "") != "")


def number(text: str) -> str:
    """A numeric cell at 4 significant digits; anything else unchanged."""
    try:
        return cell_text(float(text))
    except ValueError:
        return text


def roofline(row: Row) -> dict[str, str]:
    return {
        "case": fields(row, "product", "k", "n", "torch_threads"),
        "backend": row["library"],
        "median_s": row["median_s"],
        "min_s": row["min_s"],
        "note": f"{number(row['gflops'])} GFLOP/s",
    }


def model_epoch(row: Row) -> dict[str, str]:
    return {
        "case": f"{row['loss']} loss, {row['steps']} steps, shards {row['shards']}"
        + (f", {row['torch_threads']} thread(s)" if row.get("torch_threads") else ""),
        "median_s": row["epoch_median_s"],
        "min_s": row["epoch_min_s"],
        "max_s": row.get("epoch_max_s", ""),
    }


def policy_step(row: Row) -> dict[str, str]:
    return {
        "case": f"oes, {row['gradient']}, shards {row['shards']}",
        "dtype": "float32",
        "median_s": row["median_step_s"],
        "min_s": row.get("min_step_s", ""),
        "max_s": row.get("max_step_s", ""),
        "note": f"first step {number(row['first_step_s'])} s",
    }


def peer_problem(row: Row) -> dict[str, str]:
    threads = f", {row['torch_threads']} thread(s)" if row["torch_threads"] else ""
    backend = "jax" if row["implementation"] == "phbench-jax" else "torch"
    versus = f"{number(row['vs_torchdyn'])} x torchdyn" if row["vs_torchdyn"] else ""
    return {
        "case": f"{row['implementation']}, {row['gradient']}{threads}, shards {row['shards']}",
        "backend": backend,
        "note": versus,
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
        "backend": "torch",
        "dtype": "float64",
        "batch": "4",
        "note": f"steady speedup {number(row['steady_speedup'])}, total "
        f"{number(row['total_speedup'])}, machine ceiling {number(row['machine_scaling'])}",
    }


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
        "case": f"{row['case']}, {row['runs']} runs",
        "backend": "jax",
        "dtype": "float64",
        "median_s": str(seconds),
        "ratio": row["speedup"],
        "note": note,
    }


ADAPTERS: dict[str, Callable[[Row], dict[str, str]]] = {
    "roofline": roofline,
    "model_epoch": model_epoch,
    "policy_step": policy_step,
    "peer_problem": peer_problem,
    "end_to_end": end_to_end,
    "sweep_throughput": sweep_throughput,
    "parameter_sweep": parameter_sweep,
}


def suite_row(module: str, row: Row, provenance_keys: Sequence[str]) -> dict[str, str]:
    """A benchmark's CSV row in the suite's columns (provenance columns kept first)."""
    machine = {key: row[key] for key in provenance_keys if key in row}
    common = {column: row.get(column, "") for column in COLUMNS}
    return machine | common | {"benchmark": FILE_NAMES[module]} | ADAPTERS[module](row)


def run_benchmark(module: str, arguments: Sequence[str], out: Path) -> float:
    """``python -m benchmarks.<module> arguments --out out``; returns its wall seconds."""
    command = [sys.executable, "-m", f"benchmarks.{module}", *arguments, "--out", str(out)]
    environment = os.environ | {"OMP_NUM_THREADS": "1"}
    print(f"== {' '.join(command[2:])}", flush=True)
    start = time.perf_counter()
    subprocess.run(command, check=True, env=environment, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.suite")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    parser.add_argument("--only", nargs="+", choices=list(ARGUMENTS), default=list(ARGUMENTS))
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    machine = provenance()
    rows: list[dict[str, Any]] = []
    seconds = {}
    for module in args.only:
        full, quick = ARGUMENTS[module]
        arguments = (quick if args.quick else full).split()
        seconds[module] = run_benchmark(module, arguments, args.out)
    for module in ARGUMENTS:  # today's file of every benchmark in the folder, rerun or not
        path = args.out / f"{result_stem(FILE_NAMES[module], machine['date'], machine['host'])}.csv"
        if path.is_file():
            rows += [suite_row(module, row, list(machine)) for row in read_rows(path)]
    stem = result_stem("suite", machine["date"], machine["host"]).removeprefix("suite-")
    write_csv(args.out / f"{stem}.csv", rows)
    table = markdown_table(COLUMNS, [[number(row[c]) for c in COLUMNS] for row in rows])
    durations = ", ".join(f"{module} {value:.0f} s" for module, value in seconds.items())
    notes = (
        f"- command: `python -m benchmarks.suite{' --quick' if args.quick else ''}"
        f"{'' if args.only == list(ARGUMENTS) else ' --only ' + ' '.join(args.only)}`\n"
        f"- wall time per benchmark: {durations}\n"
        "- every row's own provenance (machine, load, versions of "
        f"{', '.join(PACKAGES)}) is in the CSV; each benchmark's file beside this one "
        "describes its columns"
    )
    write_markdown(
        args.out / f"{stem}.md", "Performance suite", [machine_summary(machine), notes, table]
    )
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
