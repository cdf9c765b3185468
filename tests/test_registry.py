"""The plugin registry: entry-point discovery, broken plugins, duplicates, env switches."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from distributions import install_distribution, run_phbench

from phbench import PluginError, hookimpl
from phbench.registry import PluginLoadWarning, Registry, load_registry

GOOD_PLUGIN = '''
from phbench import Parameter, System, constant_matrix, hookimpl, standard_tasks


class Spring(System):
    """A unit mass on a linear spring: H = p^2 / 2 + k q^2 / 2."""

    name = "throwaway_spring"
    n = 1
    m = 1
    angles = (False,)
    periodic = (False,)
    parameters = {"stiffness": Parameter(2.0, "N/m", "spring constant")}
    tasks = standard_tasks((1.0,))

    def mass_inv(self, xp, q):
        return constant_matrix(xp, q, [[1.0]])

    def potential(self, xp, q):
        return 0.5 * self.stiffness * q[:, 0] ** 2

    def input_matrix(self, xp, q):
        return constant_matrix(xp, q, [[1.0]])

    def damping(self, xp, q):
        return constant_matrix(xp, q, [[0.0]])


@hookimpl
def phbench_systems():
    return [Spring]
'''

BROKEN_PLUGIN = "raise RuntimeError('this plugin is broken on purpose')\n"


@pytest.fixture
def site(tmp_path: Path) -> Path:
    site = tmp_path / "site"
    site.mkdir()
    install_distribution(site, "throwaway-good", "1.2.3", {"throwaway_good": GOOD_PLUGIN})
    install_distribution(site, "throwaway-broken", "0.0.1", {"throwaway_broken": BROKEN_PLUGIN})
    return site


def test_fresh_install_lists_builtins() -> None:
    """Three systems and two backends come with phbench itself."""
    registry = load_registry()
    assert {"planar", "torsional", "two_link"} <= set(registry.names("system"))
    assert {"torch", "jax"} <= set(registry.names("backend"))
    assert registry.info("system", "planar").distribution == "phbench"


def test_installed_distribution_is_discovered_and_broken_one_reported(site: Path) -> None:
    result = run_phbench(site, "list")
    assert result.returncode == 0, result.stderr
    rows = [line.split() for line in result.stdout.splitlines()]
    assert ["system", "throwaway_spring", "throwaway-good", "1.2.3", "throwaway_good"] in rows
    assert any(row[:2] == ["system", "planar"] for row in rows)
    assert "throwaway_broken" in result.stderr and "broken on purpose" in result.stderr
    assert "Traceback" not in result.stderr


def test_discovered_system_runs(site: Path, tmp_path: Path) -> None:
    out = tmp_path / "spring.csv"
    result = run_phbench(site, "simulate", "throwaway_spring", "--T", "0.5", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 0


def test_autoload_switches(site: Path) -> None:
    off = run_phbench(site, "list", env={"PHBENCH_DISABLE_PLUGIN_AUTOLOAD": "1"})
    assert off.returncode == 0 and len(off.stdout.splitlines()) == 1  # the header alone
    only = run_phbench(site, "list", env={"PHBENCH_PLUGINS": "planar,torch"})
    names = [line.split()[1] for line in only.stdout.splitlines()[1:]]
    assert names == ["planar", "torch"]
    assert "broken" not in only.stderr


def test_broken_plugin_warns_in_process(site: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(site))
    registry = Registry()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        registry.load_entry_points(["throwaway_broken", "throwaway_good", "planar"])
    assert [w.category for w in caught] == [PluginLoadWarning]
    assert "throwaway_broken" in str(caught[0].message)
    assert registry.names("system") == ["planar", "throwaway_spring"]


class _Duplicate:
    name = "planar"


class _DuplicatePlugin:
    @hookimpl
    def phbench_systems(self) -> list[type]:
        return [_Duplicate]


def test_duplicate_names_fail_naming_both_sources() -> None:
    registry = Registry()
    registry.load_entry_points(["planar"])
    with pytest.raises(PluginError) as error:
        registry.register(_DuplicatePlugin(), "shadow_pendulum", "shadow-dist", "9.9")
    message = str(error.value)
    assert "'planar'" in message and "phbench 0.1.0" in message
    assert "shadow_pendulum" in message and "shadow-dist 9.9" in message


def test_unknown_name_lists_known_ones() -> None:
    with pytest.raises(PluginError, match=r"unknown backend 'numpyish' \(known: .*torch"):
        load_registry().backend("numpyish")
