"""An external Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes on
loopback. A sweep survives a worker killed mid-run and a client killed and restarted, and
its store equals an uninterrupted local sweep's: no run lost, none stored twice. A cluster
of processes with kills and restarts: the ``long`` tier (``make test-long``, CI); the Dask
executor's tables in the default suite are tests/test_sweep_dask.py's LocalCluster."""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from sweep_kinds import DELAY_ENV
from test_sweep_run import assert_same_tables, probe_config

import phbench.results as results
from phbench.sweep.config import load_config, read_yaml
from phbench.sweep.executors import Dask, InProcess
from phbench.sweep.expand import expand
from phbench.sweep.locks import CLAIM
from phbench.sweep.runner import run_sweep
from phbench.sweep.store import MARKER

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.long

TESTS = Path(__file__).parent
PAPER_SCALE = TESTS.parent / "configs" / "paper-scale" / "swingup.yaml"
#: What cuts the paper-scale study to a few steps of each phase; its shape (a NeuralPH of
#: 3 x 300, rollouts backpropagated through checkpointed segments, torch in float64 and
#: jax in float32) stays. The certificate is off: on a 3 x 300 model it takes minutes.
CUT_OPTIONS = {
    "rounds": 1,
    "warmup_states": 8,
    "warmup_epochs": 1,
    "refit_epochs": 1,
    "policy_trajectories": 4,
    "batch": 4,
    "horizon": 0.4,
    "policy_horizon": 0.4,
    "test": 4,
    "eval_horizon": 0.4,
    "certificate": False,
}
DELAY_S = 0.5  # of every run on the cluster's workers, so that a kill lands mid-run
RUNS = 4
WAIT_S = 60.0


@dataclass
class Cluster:
    """The scheduler's address and the worker processes."""

    address: str
    workers: list[subprocess.Popen]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def environment() -> dict[str, str]:
    """This environment with tests/ importable (the probe kind) and one thread."""
    path = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])
    return os.environ | {"PYTHONPATH": path, "OMP_NUM_THREADS": "1"}


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    """A scheduler and two single-threaded workers without nannies (a killed worker stays
    dead), each its own process; every one of them is killed at the end."""
    started: list[subprocess.Popen] = []
    log = (tmp_path / "cluster.log").open("w")

    def start(*arguments: str, **env: str) -> subprocess.Popen:
        command = [sys.executable, "-m", "dask", *arguments, "--no-dashboard"]
        process = subprocess.Popen(command, env=environment() | env, stdout=log, stderr=log)
        started.append(process)
        return process

    try:
        port = free_port()
        address = f"tcp://127.0.0.1:{port}"
        start("scheduler", "--host", "127.0.0.1", "--port", str(port))
        worker = ("worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny")
        workers = [start(*worker, **{DELAY_ENV: str(DELAY_S)}) for _ in range(2)]
        with distributed.Client(address, timeout=f"{WAIT_S}s") as client:
            client.wait_for_workers(2, timeout=WAIT_S)
        yield Cluster(address, workers)
    finally:
        for process in started:
            if process.poll() is None:
                process.kill()
        for process in started:
            process.wait(timeout=WAIT_S)
        log.close()


def in_flight(runs: Path) -> dict[str, int]:
    """run_id -> the pid of its claim's owner, of the unfinished runs under ``runs`` (a claim
    beside a marker is inert: that of a sweep killed between storing a run and ending it)."""
    owners = {}
    for path in runs.glob(f"*/{CLAIM}"):
        try:
            if not (path.parent / MARKER).exists():
                owners[path.parent.name] = int(json.loads(path.read_text())["pid"])
        except (OSError, ValueError, KeyError):
            continue  # being written or just removed
    return owners


def wait_for(condition, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def assert_whole(folder: Path, reference: dict) -> None:  # type: ignore[type-arg]
    """The store at ``folder`` holds each run once, and the reference's tables."""
    assert len(list((folder / "runs").glob(f"*/{MARKER}"))) == RUNS
    tables = results.load(folder)
    assert tables["runs"]["run_id"].is_unique
    assert_same_tables(reference, tables)


def test_a_sweep_survives_a_killed_worker_and_a_killed_client(
    cluster: Cluster, tmp_path: Path
) -> None:
    path = tmp_path / "cluster.yaml"
    path.write_text(yaml.safe_dump(probe_config("cluster", {"seeds": list(range(RUNS))})))
    config = load_config(path)
    local = run_sweep(config, str(path), InProcess(), tmp_path / "local", stream=io.StringIO())
    reference = results.load(local.folder)

    # the client: killed while runs are in flight on the workers, then restarted
    folder = tmp_path / "client" / "cluster"
    command = [sys.executable, "-m", "phbench.cli.main", "sweep", str(path)]
    command += ["--scheduler", cluster.address, "--results", str(folder.parent)]
    client = subprocess.Popen(
        command, env=environment(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        runs = folder / "runs"
        wait_for(lambda: list(runs.glob(f"*/{MARKER}")) and in_flight(runs), "a run in flight")
    finally:
        client.kill()
        client.wait()
    again = run_sweep(config, str(path), Dask(2, cluster.address), folder.parent)
    assert again.cached >= 1 and again.counts["ok"] == RUNS - again.cached, again
    assert_whole(folder, reference)

    # a worker: killed with SIGKILL while it runs a run, which the other one then runs
    folder = tmp_path / "worker" / "cluster"
    victim = cluster.workers[0].pid
    killed: list[str] = []

    def kill_when_running() -> None:
        def running() -> bool:
            held = [run for run, pid in in_flight(folder / "runs").items() if pid == victim]
            killed.extend(held[:1])
            return bool(held)

        wait_for(running, "a run on the worker")
        os.kill(victim, signal.SIGKILL)

    killer = threading.Thread(target=kill_when_running, daemon=True)
    killer.start()
    report = run_sweep(config, str(path), Dask(2, cluster.address), folder.parent)
    killer.join()
    assert killed and cluster.workers[0].wait(timeout=WAIT_S) == -signal.SIGKILL
    assert report.counts["ok"] == RUNS and report.counts["lost"] == 0, report
    assert_whole(folder, reference)


def paper_scale_cut(folder: Path) -> Path:
    """configs/paper-scale/swingup.yaml cut to a few steps: one policy step, the co-learned
    oes controller of seed 0 on each backend (2 runs), the options of ``CUT_OPTIONS``."""
    data = read_yaml(PAPER_SCALE)
    data["name"] = "paper-scale-cut"
    data["base"]["options"].update(CUT_OPTIONS)
    data["sweep"]["grid"] = {"base.options.paradigm": ["learned"]}
    data["sweep"]["zip"][0] = {"base.options.controller": ["oes"], "base.options.iters": [1]}
    data["sweep"]["seeds"] = [0]
    path = folder / "paper-scale-cut.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_paper_scale_study_cut_to_a_few_steps_runs_on_an_external_cluster(
    cluster: Cluster, tmp_path: Path
) -> None:
    """docs/sweep.md's recipe on loopback: ``phbench sweep CONFIG --scheduler ADDRESS``
    with the paper-scale config's shape runs every run on the cluster's workers (separate
    processes, no GPU) and stores it with the options of the shipped config."""
    path = paper_scale_cut(tmp_path)
    expected = {run.run_id for run in expand(load_config(path), str(path))}
    command = [sys.executable, "-m", "phbench.cli.main", "sweep", str(path)]
    command += ["--scheduler", cluster.address, "--results", str(tmp_path / "results")]
    finished = subprocess.run(command, env=environment(), capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    assert "ok 2, failed 0" in finished.stdout, finished.stdout

    runs = results.load(tmp_path / "results" / "paper-scale-cut")["runs"]
    assert set(runs["run_id"]) == expected and len(expected) == 2
    assert set(runs["backend.name"]) == {"torch", "jax"}
    assert (runs["status"] == "ok").all()
    assert (runs["backend.device"] == "cpu").all()
    shipped = read_yaml(PAPER_SCALE)["base"]["options"]
    for option in ("model_hidden", "model_layers", "checkpoint_steps"):
        assert (runs[f"experiment.options.{option}"] == shipped[option]).all(), option
