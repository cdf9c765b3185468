"""The layout of the code: the experiment kinds on a floor of their own (``phbench.experiments``)
that every kind resolves its spec on, one progress module, and the import contracts of
pyproject.toml held (the floors import only downward, no import cycle anywhere)."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

from phbench.experiments import base
from phbench.experiments.base import get_kind

ROOT = Path(__file__).resolve().parents[1]
BUILTIN_KINDS = ("simulate", "fit", "policy", "colearn")
#: The packages whose every module the floor table of docs/architecture.md names.
NAMED_MODULES = ("sweep", "experiments")


def _pyproject() -> dict[str, Any]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", BUILTIN_KINDS)
def test_a_builtin_kind_is_a_module_of_the_experiments_floor(name: str) -> None:
    module = f"phbench.experiments.{name}"
    assert get_kind(name).module == module
    assert _pyproject()["project"]["entry-points"]["phbench"][name] == module


def test_every_kind_resolves_its_spec_with_the_one_resolve() -> None:
    for name in BUILTIN_KINDS:
        assert importlib.import_module(f"phbench.experiments.{name}").resolve is base.resolve
    copies = [
        path.name
        for path in (ROOT / "phbench" / "experiments").glob("*.py")
        if path.name != "base.py" and 'spec["backend"]' in path.read_text(encoding="utf-8")
    ]
    assert copies == []


def test_one_progress_module_serves_every_floor() -> None:
    modules = sorted(
        path.relative_to(ROOT).as_posix() for path in (ROOT / "phbench").rglob("*progress*.py")
    )
    assert modules == ["phbench/progress.py"]


def test_the_floor_table_names_every_module() -> None:
    page = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    table = page.split("## Floors", 1)[1].split("\n## ", 1)[0]
    words = set(re.findall(r"[A-Za-z_]+(?:\.py|/)?", table))
    package = ROOT / "phbench"
    names = [p.name for p in package.glob("*.py") if p.name != "__init__.py"]
    names += [f"{p.name}/" for p in package.iterdir() if (p / "__init__.py").exists()]
    for name in NAMED_MODULES:
        names += [p.stem for p in (package / name).glob("*.py") if p.name != "__init__.py"]
    assert sorted(name for name in names if name not in words) == []


def test_the_contracts_forbid_import_cycles_and_list_the_floors() -> None:
    contracts = _pyproject()["tool"]["importlinter"]["contracts"]
    acyclic = [c for c in contracts if c["type"] == "acyclic_siblings"]
    assert acyclic and {"phbench", "phbench_plugins"} <= set(acyclic[0]["ancestors"])
    (layers,) = (c["layers"] for c in contracts if c["type"] == "layers")
    floors = [floor for layer in layers for floor in layer.split(" : ")]
    order = ["phbench.sweep", "phbench.experiments", "phbench.policy", "phbench.models"]
    assert [floor for floor in floors if floor in order] == order


def test_the_import_contracts_hold() -> None:
    lint = Path(sys.executable).with_name("lint-imports")
    if not lint.exists():
        pytest.skip("import-linter is not installed")
    done = subprocess.run([lint, "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-4000:]
