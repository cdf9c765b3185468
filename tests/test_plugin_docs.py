"""The three one-file plugins of docs/plugins.md (a system, a controller, a backend) are
real: each is loaded from the page's code block and passes the kit's checks."""

from __future__ import annotations

import re
import types
from pathlib import Path

import pytest

from phbench.registry import Registry, default_registry
from phbench.testing import contract_cases, matrix_registry, run_case

PAGE = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"
SECTIONS = ("A system plugin in one file", "A controller plugin", "A backend plugin")


def _module(section: str) -> types.ModuleType:
    """The first python code block under the page's heading ``section``, as a module."""
    text = PAGE.read_text().split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```python\n(.*?)```", text, re.DOTALL)
    assert block is not None, f"no python block under {section!r}"
    module = types.ModuleType(section.replace(" ", "_"))
    exec(compile(block.group(1), f"{PAGE.name}: {section}", "exec"), module.__dict__)
    return module


@pytest.fixture(scope="module")
def registry() -> Registry:
    registry = Registry()
    registry.load_entry_points(["torch", "jax", "planar", "torsional", "two_link"])
    for section in SECTIONS:
        registry.register(_module(section), section, "docs", "0")
    return registry


def _failures(registry: Registry, name: str, checks: set[str], systems: set[str]) -> list[str]:
    """The cases of plugin ``name`` among ``checks`` on ``systems`` (backend torch or the
    example's own) that do not pass."""
    cases = [
        case
        for case in contract_cases(registry, {name})
        if case.check in checks
        and case.system in systems
        and case.backend in (None, "torch", "tiny_torch")
    ]
    assert cases
    results = [run_case(case, registry) for case in cases]
    return [
        f"{r.case.id} {r.case.check} {r.status}: {r.reason}" for r in results if r.status != "pass"
    ]


def test_the_system_example_passes(registry: Registry) -> None:
    checks = {"declaration", "tasks", "parameters", "power_balance", "energy_conservation"}
    assert _failures(registry, "spring", checks, {"spring"}) == []


def test_the_controller_example_passes_on_every_builtin_plant(registry: Registry) -> None:
    checks = {"controller_shapes", "controller_determinism", "closed_loop"}
    systems = {"planar", "torsional", "two_link", "spring"}
    assert _failures(registry, "damping_injection", checks, systems) == []


def test_the_backend_example_agrees_with_the_builtins(registry: Registry) -> None:
    checks = {"power_balance", "energy_conservation", "backend_parity"}
    assert _failures(registry, "tiny_torch", checks, {"torsional"}) == []


def test_the_documented_case_count_of_the_example_plant_is_the_kits() -> None:
    """docs/plugins.md states how many cases ``check-plugin duffing`` runs: the kit's count
    (hermetic matrix: the built-ins and the example's own package)."""
    stated = re.search(
        r"`phbench check-plugin duffing` runs (\d+) cases, (\d+) per-call ones and (\d+) "
        r"`sweep_run`",
        PAGE.read_text().replace("\n", " "),
    )
    assert stated is not None
    cases = contract_cases(matrix_registry(default_registry(), {"duffing"}), {"duffing"})
    sweeps = sum(case.check == "sweep_run" for case in cases)
    assert tuple(int(value) for value in stated.groups()) == (
        len(cases),
        len(cases) - sweeps,
        sweeps,
    )
