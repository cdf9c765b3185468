"""Where runs execute: this process, a local process pool, or a Dask cluster.

Every executor maps ``phbench.sweep.worker.execute`` over run specs and yields
``(run, outcome)`` pairs as runs finish; ``outcome`` is the exception instead when the
executor itself lost the run (a worker process died). Workers return the tables; the
caller stores them, so Dask workers need no shared filesystem.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Protocol

from phbench.errors import PhbenchError
from phbench.registry import default_registry
from phbench.sweep.locks import Sweep
from phbench.sweep.spec import RunOutcome, RunSpec
from phbench.sweep.worker import execute

Finished = tuple[RunSpec, RunOutcome | BaseException]

#: Set in every worker process so that N workers use N cores, not N x cores (each backend
#: limits its own library's threads too: ``Backend.limit_threads``).
THREAD_LIMITS = {
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
}
#: Seconds between a pool worker's checks that the sweep that started it is alive.
PARENT_POLL_S = 1.0


class Executor(Protocol):
    """Runs specs and yields them as they finish; a context manager."""

    description: str

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...

    def run(self, runs: Iterable[RunSpec], sweep: Sweep | None = None) -> Iterator[Finished]:
        """Execute ``runs`` (claimed for ``sweep`` when given) and yield each as it
        finishes."""
        ...


def limit_threads() -> None:
    """One intra-op thread for BLAS and every backend's library in this (worker) process."""
    os.environ.update(THREAD_LIMITS)  # read by the libraries when they are loaded
    registry = default_registry()
    for name in registry.names("backend"):
        registry.info("backend", name).factory.limit_threads()


def _exit_when_orphaned(parent: int) -> None:
    """Exit this process once ``parent`` is no longer its parent (the sweep died: killed,
    out of memory). Nobody would store what it computes, and its claim is stale already."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def start_pool_worker(parent: int) -> None:
    """Initializer of a pool worker: one thread per library (``limit_threads``), and a
    daemon thread that ends the worker when the sweep process ``parent`` dies."""
    limit_threads()
    threading.Thread(
        target=_exit_when_orphaned, args=(parent,), name="phbench-orphan-watch", daemon=True
    ).start()


class InProcess:
    """One run after another in this process."""

    description = "in-process"

    def __enter__(self) -> InProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def run(self, runs: Iterable[RunSpec], sweep: Sweep | None = None) -> Iterator[Finished]:
        for run in runs:
            yield run, execute(run, sweep)


class ProcessPool:
    """A local pool of ``workers`` spawned processes, one thread each, which end when the
    sweep process that started them dies."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.description = f"process pool of {workers} workers"
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> ProcessPool:
        context = multiprocessing.get_context("spawn")
        self._pool = ProcessPoolExecutor(
            self.workers, context, initializer=start_pool_worker, initargs=(os.getpid(),)
        )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def run(self, runs: Iterable[RunSpec], sweep: Sweep | None = None) -> Iterator[Finished]:
        assert self._pool is not None, "use ProcessPool as a context manager"
        futures = {self._pool.submit(execute, run, sweep): run for run in runs}
        for future in as_completed(futures):
            error = future.exception()
            yield futures[future], future.result() if error is None else error


class Dask:
    """A ``distributed.LocalCluster`` of ``workers`` processes, or the scheduler at ``address``."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers = workers
        self.address = address
        where = f"scheduler {address}" if address else f"local cluster of {workers} workers"
        self.description = f"dask, {where}"
        self._cluster: Any = None
        self._client: Any = None

    def __enter__(self) -> Dask:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise PhbenchError(
                "--executor dask needs dask and distributed (pip install 'phbench[dask]')"
            ) from None
        if self.address is None:
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.WARNING,
            )
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(self.address, timeout="10s")
            except OSError as error:
                raise PhbenchError(
                    f"--scheduler {self.address}: cannot connect ({error})"
                ) from None
        self._client.run(limit_threads)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def run(self, runs: Iterable[RunSpec], sweep: Sweep | None = None) -> Iterator[Finished]:
        from distributed import as_completed as dask_completed

        runs = list(runs)
        keys = [f"phbench-run-{r.run_id}" for r in runs]
        futures = self._client.map(execute, runs, sweep=sweep, key=keys)
        by_key = {future.key: run for future, run in zip(futures, runs, strict=True)}
        for future in dask_completed(futures):
            try:
                outcome: RunOutcome | BaseException = future.result()
            except Exception as error:  # the worker died, not the experiment
                outcome = error
            future.release()
            yield by_key[future.key], outcome


def make_executor(kind: str, workers: int, scheduler: str | None = None) -> Executor:
    """``local`` (in-process for one worker, else a pool) or ``dask``."""
    if workers < 1:
        raise PhbenchError(f"--workers must be at least 1, got {workers}")
    if kind == "dask" or scheduler is not None:
        return Dask(workers, scheduler)
    if kind != "local":
        raise PhbenchError(f"--executor must be local or dask, got {kind!r}")
    return InProcess() if workers == 1 else ProcessPool(workers)
