"""Several sweeps of one results folder split the runs: claims, heartbeats, takeovers."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import yaml
from test_sweep_run import probe_config

from phbench.sweep import locks
from phbench.sweep.config import parse_config
from phbench.sweep.executors import PARENT_POLL_S
from phbench.sweep.expand import expand
from phbench.sweep.locks import CLAIM, is_stale, release, try_claim
from phbench.sweep.worker import execute

ROOT = Path(__file__).resolve().parents[1]


def test_one_claim_wins_and_a_live_claim_is_refused(tmp_path: Path) -> None:
    first = try_claim(tmp_path / "run")
    assert first is not None and locks.held(first)
    assert try_claim(tmp_path / "run") is None  # this live process holds it
    release(first)
    assert not (tmp_path / "run" / CLAIM).exists()
    assert try_claim(tmp_path / "run") is not None


def test_stale_claims_are_taken_over(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    folder.mkdir()
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    owner = {"host": socket.gethostname(), "pid": int(dead.stdout), "token": "x"}
    (folder / CLAIM).write_text(json.dumps(owner))
    assert is_stale(folder / CLAIM)  # its owner on this host is gone
    taken = try_claim(folder)
    assert taken is not None and locks.held(taken)
    other = {"host": "another-host", "pid": 1, "token": "y"}
    (folder / CLAIM).write_text(json.dumps(other))
    assert not is_stale(folder / CLAIM)  # fresh heartbeat, owner elsewhere
    old = time.time() - locks.STALE_S - 1
    os.utime(folder / CLAIM, (old, old))
    assert is_stale(folder / CLAIM)  # no heartbeat for longer than STALE_S
    sweep = locks.this_sweep(tmp_path)
    mine = other | {"sweep": {"host": "another-host", "pid": 1, "id": sweep.id}}
    (folder / CLAIM).write_text(json.dumps(mine))
    assert not is_stale(folder / CLAIM)  # held for another sweep
    assert is_stale(folder / CLAIM, sweep=sweep)  # an attempt this sweep gave up (lost worker)
    orphan = other | {"sweep": owner | {"id": "z"}}
    (folder / CLAIM).write_text(json.dumps(orphan))
    assert is_stale(folder / CLAIM)  # the sweep that would store it is gone
    (tmp_path / "live").mkdir()
    (tmp_path / "live" / CLAIM).write_text(json.dumps(mine))
    locks.clear_stale(tmp_path)  # as a sweep starting does
    assert not (folder / CLAIM).exists() and (tmp_path / "live" / CLAIM).exists()


def test_a_worker_that_does_not_see_the_results_folder_runs_unclaimed(tmp_path: Path) -> None:
    run = expand(parse_config(probe_config("apart", {}), "t.yaml"), "t.yaml")[0]
    absent = tmp_path / "elsewhere" / "runs"  # the results folder on the sweep's machine
    assert execute(run, locks.this_sweep(absent)).status == "ok"
    assert not absent.parent.exists()


def test_two_sweeps_at_once_compute_each_run_once(tmp_path: Path) -> None:
    """Two ``phbench sweep`` processes on one folder at once: each run is claimed by one of
    them. The runs are probes that sleep 0.5 s (long enough for the sweeps to overlap,
    without the CPU a real run of that length takes)."""
    config = probe_config("two-at-once", {"seeds": list(range(8))}, sleep=0.5)
    path = tmp_path / "two-at-once.yaml"
    path.write_text(yaml.safe_dump(config))
    command = [sys.executable, "-m", "phbench.cli.main", "sweep", str(path)]
    command += ["--results", str(tmp_path), "--workers", "1"]
    tests = str(Path(__file__).parent)  # the probe kind's module
    env = os.environ | {"OMP_NUM_THREADS": "1", "PYTHONPATH": tests}
    sweeps = [
        subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        for _ in range(2)
    ]
    logs = [process.communicate(timeout=600)[1] for process in sweeps]
    assert [process.returncode for process in sweeps] == [0, 0], logs
    computed = [set(re.findall(r"^run (\w+) ok ", log, re.M)) for log in logs]
    assert not computed[0] & computed[1], "a run was computed by both sweeps"
    runs = {p.name for p in (tmp_path / "two-at-once" / "runs").iterdir()}
    assert computed[0] | computed[1] == runs and len(runs) == 8
    assert not list((tmp_path / "two-at-once" / "runs").glob(f"*/{CLAIM}"))


def session_processes(session: int) -> list[int]:
    """Pids of the live processes of session ``session`` (field 6 of /proc/PID/stat)."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            state, _, _, sid = stat.read_text().rsplit(")", 1)[1].split()[:4]
        except OSError:
            continue
        if int(sid) == session and state != "Z":
            members.append(int(stat.parent.name))
    return members


def test_pool_workers_end_when_their_sweep_is_killed(tmp_path: Path) -> None:
    config = yaml.safe_load((ROOT / "configs" / "quick-simulate.yaml").read_text())
    config["base"]["options"] |= {"batch": 64, "horizon": 20.0, "dt": 0.001}  # runs of seconds
    path = tmp_path / "quick-simulate.yaml"
    path.write_text(yaml.safe_dump(config))
    command = [sys.executable, "-m", "phbench.cli.main", "sweep", str(path)]
    command += ["--results", str(tmp_path), "--workers", "2"]
    sweep = subprocess.Popen(command, start_new_session=True, stderr=subprocess.DEVNULL)
    runs = tmp_path / "quick-simulate" / "runs"
    deadline = time.monotonic() + 300
    while len(list(runs.glob(f"*/{CLAIM}"))) < 2:  # both workers are running a run
        assert sweep.poll() is None and time.monotonic() < deadline, "no run started"
        time.sleep(0.2)
    sweep.kill()
    sweep.wait()
    deadline = time.monotonic() + 10 * PARENT_POLL_S + 5
    while session_processes(sweep.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert session_processes(sweep.pid) == [], "pool workers outlived their sweep"
