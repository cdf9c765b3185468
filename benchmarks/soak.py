"""Soak test of the sweep and its store: many tiny runs through the process pool while the
sweep is killed with SIGKILL at random moments and started again, until it ends by itself.

Each *life* of the sweep process (only it: its workers are orphaned) is SIGKILLed after
``--kill-every`` x U(0.5, 1.5) s and restarted, the life after ``--max-lives`` runs to its
end; the VmRSS (MiB) of the sweep and of its workers is read every ``--sample`` s. Then the
store is checked (benchmarks/README.md, "Soak"); ``rss_ratio`` is the sweep's largest peak
in the last quarter of the lives that stored runs over its peak in the first (flat: <=
1.2). Exit status 1 unless every run is stored once.
"""

from __future__ import annotations

import argparse
import json
import random
import signal
import subprocess
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import yaml

from benchmarks.harness import benchmark_parser, markdown_table, phbench_command, rss_mb, start
from benchmarks.sweep_throughput import small_sweep
from phbench.sweep.config import parse_config
from phbench.sweep.expand import expand
from phbench.sweep.store import Store
from phbench.sweep.store_check import check_store

NAME = "soak"
ORPHAN_GRACE_S = 10.0
LIFE_COLUMNS = ("life", "seconds", "ended", "stored", "sweep_rss_mb", "worker_rss_mb")


def session_members(session: int) -> list[int]:
    """Pids of the live processes whose session id is ``session`` (field 6 of /proc/PID/stat)."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == session and fields[0] != "Z":
            members.append(int(stat.parent.name))
    return members


@dataclass
class Life:
    """One sweep process from its start to its kill or its exit: its row of the lives table
    (``LIFE_COLUMNS``: seconds, how it ended, runs stored by its end, peak RSS of the sweep and
    of its largest worker, MiB), the runs stored before it and its session id."""

    life: int
    seconds: float = 0.0
    ended: str = ""
    stored: int = 0
    sweep_rss_mb: float = 0.0
    worker_rss_mb: float = 0.0
    stored_before: int = 0
    session: int = 0


def stored_count(store: Store) -> int:
    """The runs with a completion marker in the store."""
    return len(list(store.runs.glob("*/complete.json")))


def live(
    number: int, command: Sequence[str], deadline: float | None, sample_s: float, store: Store
) -> Life:
    """Run one life of the sweep: until it exits, or SIGKILL it at ``deadline``. Its output
    goes to ``life-<number>.log`` beside the store."""
    log_path = store.root.parent.parent / f"life-{number}.log"
    began = time.perf_counter()
    with log_path.open("wb") as log:
        process = subprocess.Popen(
            command, start_new_session=True, stdout=log, stderr=subprocess.STDOUT
        )
        life = Life(number, stored_before=stored_count(store), session=process.pid)
        while process.poll() is None:
            if deadline is not None and time.perf_counter() >= deadline:
                process.send_signal(signal.SIGKILL)
                process.wait()
                life.ended = "killed"
                break
            workers = [pid for pid in session_members(process.pid) if pid != process.pid]
            life.sweep_rss_mb = max(life.sweep_rss_mb, rss_mb(process.pid))
            life.worker_rss_mb = max([life.worker_rss_mb, *map(rss_mb, workers)])
            time.sleep(sample_s)
    if not life.ended:
        life.ended = f"exit {process.returncode}"
        if process.returncode:
            tail = log_path.read_text(errors="replace").strip().splitlines()[-1:]
            life.ended += f": {tail[0][:300]}" if tail else ""
    life.seconds = time.perf_counter() - began
    life.stored = stored_count(store)
    return life


def lives_until_done(args: argparse.Namespace, config_path: Path, store: Store) -> list[Life]:
    """The sweep's lives, each killed after a random delay, the last run to its end."""
    results = str(store.root.parent)
    command = phbench_command(
        "sweep", str(config_path), "--results", results, "--workers", str(args.workers)
    )
    draw = random.Random(args.seed)
    lives: list[Life] = []
    while not lives or lives[-1].ended == "killed":
        delay = args.kill_every * draw.uniform(0.5, 1.5)
        last = len(lives) >= args.max_lives
        deadline = None if last else time.perf_counter() + delay
        lives.append(live(len(lives), command, deadline, args.sample, store))
        print(json.dumps(asdict(lives[-1])), flush=True)
    return lives


def checked_store(expected: set[str], store: Store) -> dict[str, int]:
    """The store's counts as a user would check them (see the module)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # damaged runs are counted below, not warned about
        runs_table = store.read().tables.get("runs")
    run_ids = [] if runs_table is None else list(runs_table["run_id"])
    return {
        "stored": len(set(run_ids)),
        "lost": len(expected - set(run_ids)),
        "duplicated": len(run_ids) - len(set(run_ids)),
        "damaged": check_store(store).damaged,
    }


def soak(args: argparse.Namespace, folder: Path) -> tuple[list[Life], dict[str, Any]]:
    """Run the soak in ``folder``; the lives and the summary row."""
    data = small_sweep(args.runs, args.horizon) | {"name": "soak"}
    config_path = folder / "soak.yaml"
    config_path.write_text(yaml.safe_dump(data), encoding="utf-8")
    planned = expand(parse_config(data, str(config_path)), str(config_path))
    store = Store(folder / "results" / "soak")
    began = time.perf_counter()
    lives = lives_until_done(args, config_path, store)
    total_s = time.perf_counter() - began
    time.sleep(ORPHAN_GRACE_S)
    orphans = sum(len(session_members(life.session)) for life in lives)
    counts = checked_store({run.run_id for run in planned}, store)
    peaks = [life.sweep_rss_mb for life in lives if life.stored > life.stored_before]
    tail = peaks[-max(1, len(peaks) // 4) :]
    summary = {
        "runs": args.runs,
        "workers": args.workers,
        "lives": len(lives),
        "kills": sum(life.ended == "killed" for life in lives),
        **counts,
        "orphans_left": orphans,
        "peak_sweep_rss_mb": max(life.sweep_rss_mb for life in lives),
        "peak_worker_rss_mb": max(life.worker_rss_mb for life in lives),
        "rss_ratio": max(tail) / peaks[0] if peaks else float("nan"),
        "total_s": total_s,
    }
    return lives, summary


def main(argv: Sequence[str] | None = None) -> int:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--horizon", type=float, default=0.05, help="seconds simulated per run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--kill-every", type=float, default=30.0, help="mean seconds per life")
    parser.add_argument("--max-lives", type=int, default=200, help="then the sweep may finish")
    parser.add_argument("--sample", type=float, default=0.5, help="seconds between RSS reads")
    parser.add_argument("--seed", type=int, default=0, help="of the kill delays")
    invocation = start(parser, argv)
    args = invocation.args
    with tempfile.TemporaryDirectory(prefix="phbench-soak-") as folder:
        lives, summary = soak(args, Path(folder))
    lives_table = markdown_table(LIFE_COLUMNS, [asdict(life) for life in lives])
    invocation.write(
        NAME, "Soak", [summary], list(summary),
        f"{args.runs} simulate runs (planar, torch float64, batch 4, {args.horizon} s at dt "
        f"0.01) through a pool of {args.workers} workers; the sweep process SIGKILLed after "
        f"{args.kill_every:g} x U(0.5, 1.5) s, restarted at once, until it ended",
        "rss_ratio: the largest peak RSS of the sweep in the last quarter of the lives that "
        "stored runs over its peak in the first such life (flat: <= 1.2)",
        f"lives:\n\n{lives_table}\n",
    )  # fmt: skip
    ok = summary["lost"] == summary["duplicated"] == summary["damaged"] == 0
    return 0 if ok and summary["stored"] == args.runs else 1


if __name__ == "__main__":
    raise SystemExit(main())
