"""The contract kit as a pytest plugin: one line in a package's ``tests/conftest.py``::

    pytest_plugins = ["phbench.testing.plugin"]

adds one test per contract case to the tests collected from that folder, named after the
check and the case (``test_power_balance[duffing-jax]``,
``test_closed_loop[duffing-oes-jax]``). The plugins under test are those of the
distribution whose ``pyproject.toml`` is at pytest's rootdir (``[project] name``), so a
package checks its own plugins against every installed system, controller and backend.
``--phbench-plugins a,b`` (or the ini option ``phbench_plugins = a b``) names them instead.

A failing case reports the check's one-line reason (property, plant, state); a case that
does not apply (e.g. a controller that needs m = n) is skipped with the reason.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from phbench.registry import Registry, default_registry
from phbench.testing.cases import Case, contract_cases, execute
from phbench.testing.failures import ContractError, NotApplicableError

PLUGIN = "phbench.testing.plugin"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.getgroup("phbench").addoption(
        "--phbench-plugins",
        default=None,
        metavar="NAMES",
        help="comma-separated phbench plugin names to run the contract kit on "
        "(default: the plugins of the distribution in the rootdir's pyproject.toml)",
    )
    parser.addini("phbench_plugins", "phbench plugin names to run the contract kit on", "args")


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> pytest.Collector | None:
    """The contract tests hang under the conftest.py that names this plugin."""
    if file_path.name != "conftest.py":
        return None
    conftest = parent.config.pluginmanager.get_plugin(str(file_path))
    declared = getattr(conftest, "pytest_plugins", ())
    if PLUGIN not in ([declared] if isinstance(declared, str) else list(declared)):
        return None
    return ContractFile.from_parent(parent, path=file_path)


def _normalized(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def plugins_under_test(config: pytest.Config, registry: Registry) -> set[str]:
    """The plugin names given by option or ini, else those of the rootdir's distribution."""
    option = config.getoption("phbench_plugins")
    if option:
        return {name.strip() for name in option.split(",") if name.strip()}
    if names := config.getini("phbench_plugins"):
        return set(names)
    pyproject = config.rootpath / "pyproject.toml"
    try:
        distribution = tomllib.loads(pyproject.read_text())["project"]["name"]
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        raise pytest.UsageError(
            f"phbench contract kit: no [project] name in {pyproject}; "
            "name the plugins with --phbench-plugins"
        ) from None
    names = {
        info.name
        for info in registry.all()
        if _normalized(info.distribution) == _normalized(distribution)
    }
    if not names:
        raise pytest.UsageError(
            f"phbench contract kit: no installed plugin comes from {distribution!r} "
            "(install the package, e.g. `pip install -e .`, and see `phbench list`)"
        )
    return names


class ContractFile(pytest.File):
    """The contract cases of the plugins under test, one item each."""

    def collect(self) -> Iterator[pytest.Item]:
        registry = default_registry()
        for case in contract_cases(registry, plugins_under_test(self.config, registry)):
            yield ContractItem.from_parent(self, name=case.test_name, case=case)


class ContractItem(pytest.Item):
    """One contract case."""

    def __init__(self, *, case: Case, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.case = case

    def runtest(self) -> None:
        try:
            execute(self.case, default_registry())
        except NotApplicableError as reason:
            pytest.skip(str(reason))

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None) -> Any:
        if isinstance(excinfo.value, ContractError):
            return f"{self.case.check} failed for {self.case.id}: {excinfo.value}"
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self) -> tuple[Path, int | None, str]:
        return self.path, None, self.name
