"""Dask: a sweep on a LocalCluster of 2 worker processes gives the local executor's tables."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from test_sweep_run import assert_same_tables

import phbench.results as results
from phbench.sweep.config import parse_config
from phbench.sweep.executors import Dask, InProcess
from phbench.sweep.runner import run_sweep

pytest.importorskip("distributed")

CONFIG = {
    "name": "dask",
    "base": {
        "system": {"name": "planar"},
        "options": {"horizon": 0.2, "dt": 0.05, "batch": 2},
    },
    "sweep": {"grid": {"base.system.parameters.mass": [0.5, 1.0]}, "seeds": [0, 1]},
}


def test_dask_local_cluster_matches_local_executor(tmp_path: Path) -> None:
    config = parse_config(CONFIG, "dask.yaml")
    local = run_sweep(config, "dask.yaml", InProcess(), tmp_path / "a", stream=io.StringIO())
    distributed = run_sweep(config, "dask.yaml", Dask(2), tmp_path / "b", stream=io.StringIO())
    assert distributed.counts["ok"] == 4
    tables = results.load(distributed.folder)
    assert tables["runs"]["provenance.host"].notna().all()
    assert_same_tables(results.load(local.folder), tables)
