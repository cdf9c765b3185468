"""The contract kit as a pytest plugin: one line in a package's ``tests/conftest.py``::

    pytest_plugins = ["phbench.testing.plugin"]

adds one test per contract case to the tests collected from that folder, named after the
check and the case (``test_power_balance[duffing-jax]``,
``test_closed_loop[duffing-oes-jax]``). The plugins under test are those of the
distribution whose ``pyproject.toml`` is at pytest's rootdir (``[project] name``), or of
the distributions named by the ini option ``phbench_distributions = a b``, or the plugins
named by ``--phbench-plugins a,b`` (ini ``phbench_plugins = a b``). They are checked
against the built-ins and the other plugins of their own distributions only
(``phbench.testing.cases.matrix_registry``), so the matrix and its verdicts are the same
whatever else is installed; ``--phbench-installed`` checks every installed plugin against
every other instead.

A failing case reports the check's one-line reason (property, plant, state); a case that
does not apply (e.g. a controller that needs m = n) is skipped with the reason, and so is a
case not run because a check it depends on fails (``not run: the declaration check fails:
...``).
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from phbench.registry import Registry, default_registry, distribution_key
from phbench.shapes import ShapeError
from phbench.testing.cases import Case, contract_cases, execute, matrix_registry
from phbench.testing.failures import ContractError, NotApplicableError, NotRunError

PLUGIN = "phbench.testing.plugin"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.getgroup("phbench").addoption(
        "--phbench-plugins",
        default=None,
        metavar="NAMES",
        help="comma-separated phbench plugin names to run the contract kit on "
        "(default: the plugins of the distribution in the rootdir's pyproject.toml)",
    )
    parser.getgroup("phbench").addoption(
        "--phbench-installed",
        action="store_true",
        help="run the contract kit on every installed plugin, each against all the others "
        "(default: the plugins under test against the built-ins and their own packages)",
    )
    parser.addini("phbench_plugins", "phbench plugin names to run the contract kit on", "args")
    parser.addini(
        "phbench_distributions",
        "distributions whose phbench plugins the contract kit runs on "
        "(default: the rootdir's pyproject.toml [project] name)",
        "args",
    )


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> pytest.Collector | None:
    """The contract tests hang under the conftest.py that names this plugin."""
    if file_path.name != "conftest.py":
        return None
    conftest = parent.config.pluginmanager.get_plugin(str(file_path))
    declared = getattr(conftest, "pytest_plugins", ())
    if PLUGIN not in ([declared] if isinstance(declared, str) else list(declared)):
        return None
    return ContractFile.from_parent(parent, path=file_path)


def plugins_under_test(config: pytest.Config, registry: Registry) -> set[str]:
    """The plugin names given by option or ini, else those of the distributions named by
    the ini option ``phbench_distributions``, else those of the rootdir's distribution."""
    option = config.getoption("phbench_plugins")
    if option:
        return {name.strip() for name in option.split(",") if name.strip()}
    if names := config.getini("phbench_plugins"):
        return set(names)
    distributions = config.getini("phbench_distributions") or [_rootdir_distribution(config)]
    wanted = {distribution_key(name) for name in distributions}
    names = {info.name for info in registry.all() if distribution_key(info.distribution) in wanted}
    if not names:
        raise pytest.UsageError(
            f"phbench contract kit: no installed plugin comes from {', '.join(sorted(wanted))} "
            "(install the package, e.g. `pip install -e .`, and see `phbench list`)"
        )
    return names


def _rootdir_distribution(config: pytest.Config) -> str:
    """The ``[project] name`` of the rootdir's pyproject.toml."""
    pyproject = config.rootpath / "pyproject.toml"
    try:
        return str(tomllib.loads(pyproject.read_text())["project"]["name"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        raise pytest.UsageError(
            f"phbench contract kit: no [project] name in {pyproject}; "
            "name the plugins with --phbench-plugins"
        ) from None


def matrix(config: pytest.Config) -> tuple[Registry, set[str] | None]:
    """(the registry the matrix spans, the plugins under test: None for every one)."""
    installed = default_registry()
    if config.getoption("phbench_installed"):
        return installed, None
    under_test = plugins_under_test(config, installed)
    return matrix_registry(installed, under_test), under_test


class ContractFile(pytest.File):
    """The contract cases of the plugins under test, one item each."""

    def collect(self) -> Iterator[pytest.Item]:
        registry, under_test = matrix(self.config)
        for case in contract_cases(registry, under_test):
            yield ContractItem.from_parent(self, name=case.test_name, case=case, registry=registry)


class ContractItem(pytest.Item):
    """One contract case, run on the registry of its matrix."""

    def __init__(self, *, case: Case, registry: Registry, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.case = case
        self.registry = registry

    def runtest(self) -> None:
        try:
            execute(self.case, self.registry)
        except NotApplicableError as reason:
            pytest.skip(str(reason))
        except NotRunError as reason:
            pytest.skip(f"not run: {reason}")

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None) -> Any:
        if isinstance(excinfo.value, ContractError | ShapeError):
            return f"{self.case.check} failed for {self.case.id}: {excinfo.value}"
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self) -> tuple[Path, int | None, str]:
        return self.path, None, self.name
