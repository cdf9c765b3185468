"""Every sweep config the project ships (configs/, its subfolders included) validates and
expands to at least one run: a config in the docs is a command a user can type. A suite's
manifest (``suite.yaml``) is not a sweep config: tests/test_leaderboard.py loads it."""

from __future__ import annotations

from pathlib import Path

import pytest

from phbench.sweep.config import load_config
from phbench.sweep.expand import expand
from phbench.sweep.suite import MANIFEST

CONFIGS = sorted(
    path
    for path in (Path(__file__).resolve().parents[1] / "configs").rglob("*.yaml")
    if path.name != MANIFEST
)


def test_the_project_ships_configs_in_subfolders() -> None:
    folders = {path.parent.name for path in CONFIGS}
    assert {"configs", "paper", "paper-scale", "studies", "v1"} <= folders


@pytest.mark.parametrize("path", CONFIGS, ids=lambda path: path.name)
def test_shipped_config_expands(path: Path) -> None:
    assert expand(load_config(path), str(path))


def test_headline_study_is_48_runs_at_both_scales() -> None:
    root = Path(__file__).resolve().parents[1] / "configs"
    laptop, paper = (root / "swingup.yaml", root / "paper-scale" / "swingup.yaml")
    laptop_runs = expand(load_config(laptop), str(laptop))
    paper_runs = expand(load_config(paper), str(paper))
    assert len(laptop_runs) == len(paper_runs) == 48
    assert {run.spec["experiment"]["options"]["batch"] for run in laptop_runs} == {64}
    assert {run.spec["experiment"]["options"]["batch"] for run in paper_runs} == {512}
