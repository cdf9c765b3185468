"""Soak test of the sweep and its store: many tiny runs through the process pool while the
sweep is killed with SIGKILL at random moments and started again, until it ends by itself.

The sweep is ``--runs`` tiny ``simulate`` runs (planar on torch, batch 4, ``--horizon`` s
at dt 0.01, one run per seed; the config of ``benchmarks.sweep_throughput.small_sweep``),
run as ``phbench sweep CONFIG --workers N`` in a session of its own. Each *life* of the
sweep is killed with SIGKILL (the sweep process only: its pool workers are orphaned, as
when an out-of-memory killer or a lost login takes the sweep) after a delay drawn
uniformly from ``--kill-every`` x [0.5, 1.5] seconds, and a new sweep is started at once;
the life in which the sweep exits by itself is the last. Every ``--sample`` seconds the
resident memory (VmRSS) of the sweep process and of every other process of its session
(the pool workers) is read from /proc.

At the end the store is checked as a user would check it:

- ``stored``: finished runs (completion markers) whose tables load;
- ``lost``: runs of the config with no stored result (``expand`` of the config);
- ``duplicated``: rows of the loaded ``runs`` table beyond one per run id;
- ``damaged``: runs ``phbench store check`` finds damaged;
- ``orphans_left``: processes of any of the soak's sessions alive 10 s after the end.

One row per life (its length, how it ended, runs stored by its end, peak RSS of the sweep
and of its largest worker) and a summary row. Memory is flat when the sweep's peak RSS in
the last quarter of the lives that stored runs (with the most runs already in the store)
stays within 1.2x of the first such life's; ``rss_ratio`` is the largest of those peaks
over the first.

    python -m benchmarks.soak [--runs 2000] [--workers 2] [--kill-every 30] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import random
import shlex
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from benchmarks.common import cell_text, markdown_table, provenance, write_results
from benchmarks.sweep_throughput import small_sweep
from phbench.sweep.config import parse_config
from phbench.sweep.expand import expand
from phbench.sweep.store import Store
from phbench.sweep.store_check import check_store

BENCHMARK = "soak"
LIFE_COLUMNS = ("life", "seconds", "ended", "stored", "sweep_rss_mb", "worker_rss_mb")
SUMMARY_COLUMNS = (
    "runs",
    "workers",
    "lives",
    "kills",
    "stored",
    "lost",
    "duplicated",
    "damaged",
    "orphans_left",
    "peak_sweep_rss_mb",
    "peak_worker_rss_mb",
    "rss_ratio",
    "total_s",
)
ORPHAN_GRACE_S = 10.0


def rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` in MiB (0 when it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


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
    """One sweep process from its start to its kill or its exit."""

    number: int
    seconds: float = 0.0
    ended: str = ""
    stored_before: int = 0
    stored: int = 0
    session: int = 0
    sweep_rss: list[float] = field(default_factory=list)
    worker_rss: list[float] = field(default_factory=list)

    def row(self) -> dict[str, Any]:
        return {
            "life": self.number,
            "seconds": self.seconds,
            "ended": self.ended,
            "stored": self.stored,
            "sweep_rss_mb": max(self.sweep_rss, default=0.0),
            "worker_rss_mb": max(self.worker_rss, default=0.0),
        }


def stored_count(store: Store) -> int:
    return len(list(store.runs.glob("*/complete.json")))


def live(
    number: int, command: Sequence[str], deadline: float | None, sample_s: float, store: Store
) -> Life:
    """Run one life of the sweep: until it exits, or SIGKILL it at ``deadline``. Its output
    goes to ``life-<number>.log`` beside the store."""
    log_path = store.root.parent.parent / f"life-{number}.log"
    start = time.perf_counter()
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
            life.sweep_rss.append(rss_mb(process.pid))
            workers = [pid for pid in session_members(process.pid) if pid != process.pid]
            life.worker_rss.append(max((rss_mb(pid) for pid in workers), default=0.0))
            time.sleep(sample_s)
    if not life.ended:
        life.ended = f"exit {process.returncode}"
        if process.returncode:
            tail = log_path.read_text(errors="replace").strip().splitlines()[-1:]
            life.ended += f": {tail[0][:300]}" if tail else ""
    life.seconds = time.perf_counter() - start
    life.stored = stored_count(store)
    return life


def soak(args: argparse.Namespace, folder: Path) -> tuple[list[Life], dict[str, Any]]:
    """Run the soak in ``folder``; the lives and the summary row."""
    data = small_sweep(args.runs, args.horizon) | {"name": "soak"}
    config_path = folder / "soak.yaml"
    config_path.write_text(yaml.safe_dump(data), encoding="utf-8")
    planned = expand(parse_config(data, str(config_path)), str(config_path))
    expected = {run.run_id for run in planned}
    store = Store(folder / "results" / "soak")
    command = [
        sys.executable, "-m", "phbench.cli.main", "sweep", str(config_path),
        "--results", str(folder / "results"), "--workers", str(args.workers),
    ]  # fmt: skip
    draw = random.Random(args.seed)
    lives: list[Life] = []
    start = time.perf_counter()
    while not lives or lives[-1].ended == "killed":
        delay = args.kill_every * draw.uniform(0.5, 1.5)
        if len(lives) >= args.max_lives:
            delay = None  # the last life runs to its end
        deadline = None if delay is None else time.perf_counter() + delay
        lives.append(live(len(lives), command, deadline, args.sample, store))
        print(json.dumps(lives[-1].row()), flush=True)
    total_s = time.perf_counter() - start
    time.sleep(ORPHAN_GRACE_S)
    orphans = sum(len(session_members(life.session)) for life in lives)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # damaged runs are counted below, not warned about
        loaded = store.read()
    runs_table = loaded.tables.get("runs")
    run_ids = [] if runs_table is None else list(runs_table["run_id"])
    checked = check_store(store)
    working = [life for life in lives if life.stored > life.stored_before]
    peaks = [max(life.sweep_rss, default=0.0) for life in working]
    tail = peaks[-max(1, len(peaks) // 4) :]
    summary = {
        "runs": args.runs,
        "workers": args.workers,
        "lives": len(lives),
        "kills": sum(life.ended == "killed" for life in lives),
        "stored": len(set(run_ids)),
        "lost": len(expected - set(run_ids)),
        "duplicated": len(run_ids) - len(set(run_ids)),
        "damaged": checked.damaged,
        "orphans_left": orphans,
        "peak_sweep_rss_mb": max(max(life.sweep_rss, default=0.0) for life in lives),
        "peak_worker_rss_mb": max(max(life.worker_rss, default=0.0) for life in lives),
        "rss_ratio": max(tail) / peaks[0] if peaks else float("nan"),
        "total_s": total_s,
    }
    return lives, summary


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.soak")
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--horizon", type=float, default=0.05, help="seconds simulated per run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--kill-every", type=float, default=30.0, help="mean seconds per life")
    parser.add_argument("--max-lives", type=int, default=200, help="then the sweep may finish")
    parser.add_argument("--sample", type=float, default=0.5, help="seconds between RSS reads")
    parser.add_argument("--seed", type=int, default=0, help="of the kill delays")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    machine = provenance()
    with tempfile.TemporaryDirectory(prefix="phbench-soak-") as folder:
        lives, summary = soak(args, Path(folder))
    notes = (
        f"- command: `python -m benchmarks.soak {shlex.join(arguments)}`\n"
        f"- {args.runs} simulate runs (planar, torch float64, batch 4, {args.horizon} s at "
        f"dt 0.01) through a pool of {args.workers} workers; the sweep process SIGKILLed "
        f"after {args.kill_every:g} x U(0.5, 1.5) s, restarted at once, until it ended.\n"
        "- rss_ratio: the largest peak RSS of the sweep in the last quarter of the lives that "
        "stored runs over its peak in the first such life (flat: <= 1.2).\n\n"
        + write_lives_table(lives)
    )
    print(write_results(args.out, BENCHMARK, machine, [summary], SUMMARY_COLUMNS, "Soak", notes))
    ok = summary["lost"] == summary["duplicated"] == summary["damaged"] == 0
    return 0 if ok and summary["stored"] == args.runs else 1


def write_lives_table(lives: Sequence[Life]) -> str:
    """The lives as a Markdown table (the notes of the result file)."""
    rows = [life.row() for life in lives]
    return "Lives:\n\n" + markdown_table(
        LIFE_COLUMNS, [[cell_text(row[c]) for c in LIFE_COLUMNS] for row in rows]
    )


if __name__ == "__main__":
    raise SystemExit(main())
