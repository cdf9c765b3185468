"""The plugin registry: entry-point discovery, broken plugins, duplicates, env switches."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from distributions import install_distribution, run_phbench

from phbench import PluginError, hookimpl
from phbench import registry as registry_module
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

#: entry point -> (what it names, the reason its warning gives): the good plugin's module
#: under each name, referred to wrongly
WRONG_OBJECTS = {
    "wrong_class": (
        "wrong_class:Spring",
        "it names the class 'Spring', not the module that holds the hooks "
        '(write wrong_class = "wrong_class")',
    ),
    "wrong_function": (
        "wrong_function:phbench_systems",
        "it names the function 'phbench_systems', not the module that holds the hooks "
        '(write wrong_function = "wrong_function")',
    ),
    "unmarked_hook": ("unmarked_hook", "phbench_systems lacks the @phbench.hookimpl marker"),
}


@pytest.fixture
def site(tmp_path: Path) -> Path:
    site = tmp_path / "site"
    site.mkdir()
    install_distribution(site, "throwaway-good", "1.2.3", {"throwaway_good": GOOD_PLUGIN})
    install_distribution(site, "throwaway-broken", "0.0.1", {"throwaway_broken": BROKEN_PLUGIN})
    return site


@pytest.fixture
def fresh_process(monkeypatch: pytest.MonkeyPatch) -> None:
    """As in a new process: no plugin problem has been warned about yet."""
    monkeypatch.setattr(registry_module, "_WARNED", set())


@pytest.fixture(scope="module")
def wrong_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A distribution whose three entry points each name the wrong object."""
    site = tmp_path_factory.mktemp("wrong-site")
    modules = {
        name: GOOD_PLUGIN.replace("throwaway_spring", f"{name}_spring") for name in WRONG_OBJECTS
    }
    modules["unmarked_hook"] = modules["unmarked_hook"].replace("@hookimpl\n", "")
    targets = {name: target for name, (target, _) in WRONG_OBJECTS.items()}
    install_distribution(site, "wrong-objects", "0.1", modules, targets)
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
    result = run_phbench(
        site, "simulate", "throwaway_spring", "--horizon", "0.5", "--results", str(tmp_path)
    )
    assert result.returncode == 0, result.stderr
    assert len(list((tmp_path / "simulate" / "runs").glob("*/episodes.parquet"))) == 1


def test_autoload_switches(site: Path) -> None:
    off = run_phbench(site, "list", env={"PHBENCH_DISABLE_PLUGIN_AUTOLOAD": "1"})
    assert off.returncode == 0 and len(off.stdout.splitlines()) == 1  # the header alone
    only = run_phbench(site, "list", env={"PHBENCH_PLUGINS": "planar,torch"})
    names = [line.split()[1] for line in only.stdout.splitlines()[1:]]
    assert names == ["planar", "torch"]
    assert "broken" not in only.stderr


def test_broken_plugin_warns_in_process(
    site: Path, monkeypatch: pytest.MonkeyPatch, fresh_process: None
) -> None:
    monkeypatch.syspath_prepend(str(site))
    registry = Registry()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        registry.load_entry_points(["throwaway_broken", "throwaway_good", "planar"])
    assert [w.category for w in caught] == [PluginLoadWarning]
    assert "throwaway_broken" in str(caught[0].message)
    assert registry.names("system") == ["planar", "throwaway_spring"]


@pytest.mark.parametrize("name", sorted(WRONG_OBJECTS))
def test_an_entry_point_of_the_wrong_object_warns_why(
    name: str, wrong_site: Path, monkeypatch: pytest.MonkeyPatch, fresh_process: None
) -> None:
    """A class, a hook function or a module without the marker: one warning naming the
    entry point, its distribution and the mistake; nothing registered."""
    monkeypatch.syspath_prepend(str(wrong_site))
    registry = Registry()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        registry.load_entry_points([name])
    expected = (
        f"entry point {name!r} of wrong-objects 0.1 provides no system, controller, "
        f"backend, model or experiment kind: {WRONG_OBJECTS[name][1]}"
    )
    assert [str(w.message) for w in caught] == [f"phbench: {expected}"]
    assert [w.category for w in caught] == [PluginLoadWarning]
    assert registry.problems == {name: expected}
    assert registry.all() == []


def test_a_problem_is_warned_once_per_process(
    wrong_site: Path, monkeypatch: pytest.MonkeyPatch, fresh_process: None
) -> None:
    """Every registry records it; only the first load in the process warns."""
    monkeypatch.syspath_prepend(str(wrong_site))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        registries = [Registry() for _ in range(3)]
        for registry in registries:
            registry.load_entry_points(["wrong_class"])
    assert len(caught) == 1
    assert all("wrong_class" in registry.problems for registry in registries)


def test_check_plugin_says_why_an_entry_point_provides_no_plugin(wrong_site: Path) -> None:
    result = run_phbench(
        wrong_site, "check-plugin", "unmarked_hook", env={"PHBENCH_PLUGINS": "unmarked_hook"}
    )
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert lines[-1] == (
        "error: no plugin named 'unmarked_hook': the entry point 'unmarked_hook' of "
        "wrong-objects 0.1 provides no system, controller, backend, model or experiment kind: "
        "phbench_systems lacks the @phbench.hookimpl marker"
    )
    assert [line for line in lines if line.startswith("warning:")] == [
        "warning: phbench: " + lines[-1].split(": the ", 1)[1]
    ]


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
