"""The test tiers say what they are: the markers pyproject.toml declares are the markers the
tests use, and the ``long`` marker's description names every file that holds a ``long``
test (and no other)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from conftest import LONG_CHECKS

ROOT = Path(__file__).resolve().parents[1]


def declared_markers() -> dict[str, str]:
    """Marker name -> description, from pyproject.toml's pytest options."""
    options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]
    entries = options["ini_options"]["markers"]
    return dict(entry.split(": ", 1) for entry in entries)


def used_markers() -> set[str]:
    """The ``pytest.mark.NAME`` names written in the test files (parametrize and the
    built-in ones aside)."""
    builtin = {"parametrize", "skipif", "skip", "xfail", "usefixtures", "filterwarnings"}
    names = {
        name
        for path in ROOT.glob("tests/*.py")
        for name in re.findall(r"pytest\.mark\.([a-z_]+)\b", path.read_text())
    }
    return names - builtin


def test_every_declared_marker_is_used_and_every_used_one_declared() -> None:
    assert set(declared_markers()) == used_markers()


def long_files() -> set[str]:
    """The test files that mark a test ``long`` (conftest.py: the kit's ``LONG_CHECKS``)."""
    marking = {
        path.name
        for path in ROOT.glob("tests/test_*.py")
        if path.name != Path(__file__).name and "pytest.mark.long" in path.read_text()
    }
    return marking | ({"conftest.py"} if LONG_CHECKS else set())


def test_the_long_description_names_the_files_of_the_long_tests() -> None:
    description = declared_markers()["long"]
    named = set(re.findall(r"tests/(test_\w+\.py|conftest\.py)", description))
    assert named == long_files()
