"""Executors agree: the same sweeps run in this process, on a pool of 2 processes and on a
Dask LocalCluster of 2 workers give bit-identical tables (timing and provenance aside). The
Dask case is in the ``long`` tier (a cluster of processes, as tests/test_sweep_cluster.py)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from test_sweep_policy import TINY
from test_sweep_run import assert_same_tables

import phbench.results as results
from phbench.sweep.config import parse_config
from phbench.sweep.executors import Dask, Executor, InProcess, ProcessPool
from phbench.sweep.runner import run_sweep

pytest.importorskip("distributed")

SIMULATE = {
    "name": "simulate",
    "base": {
        "system": {"name": "planar"},
        "options": {"horizon": 0.2, "dt": 0.05, "batch": 2},
    },
    "sweep": {"grid": {"base.system.parameters.mass": [0.5, 1.0]}, "seeds": [0, 1]},
}
POLICY = {
    "name": "policy",
    "experiment": {"kind": "policy"},
    "base": {
        "system": {"name": "torsional"},
        "task": "swingup",
        "backend": {"name": "torch", "dtype": "float64"},
        "options": TINY,
    },
}


class Lent:
    """An entered executor lent to several sweeps: they neither start nor stop it."""

    def __init__(self, executor: Executor) -> None:
        self.executor = executor
        self.description = executor.description

    def __enter__(self) -> Lent:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def run(self, runs, sweep=None):  # type: ignore[no-untyped-def]
        return self.executor.run(runs, sweep)


#: the executors compared with the in-process one; the Dask LocalCluster (2 worker
#: processes that import everything) is in the ``long`` tier with the other clusters
EXECUTORS = {"pool": lambda: ProcessPool(2), "dask": lambda: Dask(2)}


@pytest.mark.parametrize("name", ["pool", pytest.param("dask", marks=pytest.mark.long)])
def test_executors_give_bit_identical_tables(tmp_path: Path, name: str) -> None:
    configs = [parse_config(data, f"{data['name']}.yaml") for data in (SIMULATE, POLICY)]
    tables = {}
    for label, executor in (("in-process", InProcess()), (name, EXECUTORS[name]())):
        with executor:
            for config in configs:
                report = run_sweep(
                    config, "t.yaml", Lent(executor), tmp_path / label, stream=io.StringIO()
                )
                assert report.counts["ok"] == report.total, (label, config.name)
                tables[label, config.name] = results.load(report.folder)
    assert tables[name, "simulate"]["runs"]["provenance.host"].notna().all()
    for config in configs:
        assert_same_tables(tables["in-process", config.name], tables[name, config.name])
