"""The skeleton of a system plugin package, written by ``phbench new-plugin NAME``.

``skeleton("rotor")`` gives the files of an installable package ``phbench-rotor``: the
module ``phbench_rotor.py`` with a working plant (a damped mass on a linear spring, to edit),
its entry point in the ``phbench`` group, a sweep config, and tests: the one-line hookup
of the contract kit in ``tests/conftest.py`` and a test of the plant's own physics.
"""

from __future__ import annotations

import re
from pathlib import Path
from string import Template

from phbench.errors import PhbenchError

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_]*$")

PYPROJECT = Template("""\
[build-system]
requires = ["setuptools>=64"]
build-backend = "setuptools.build_meta"

[project]
name = "$dist"
version = "0.1.0"
description = "A phbench system plugin: $name"
requires-python = ">=3.11"
dependencies = ["phbench"]

# phbench finds the plugin through this entry point: name = module.
[project.entry-points.phbench]
$name = "$module"

[tool.setuptools]
py-modules = ["$module"]

[tool.pytest.ini_options]
testpaths = ["tests"]
""")

MODULE = Template('''\
"""$name: a phbench system plugin. Edit the physics; keep the interface.

    H(q, p) = p^2 / (2 m) + 1/2 k q^2,   g(q) = 1,   D = c

q in m (a position, not an angle), p = m qdot in kg m/s, u a force in N. Each function
receives the backend's array namespace xp and a batch q of shape (B, n) and returns arrays
batched over B: M^-1 (B, n, n), V (B,), g (B, n, m), D (B, n, n).
"""

from __future__ import annotations

from typing import Any

from phbench import Parameter, System, Task, constant_matrix, hookimpl


class $cls(System):
    name = "$name"
    n = 1  # degrees of freedom: q and p in R^n
    m = 1  # inputs: u in R^m
    angles = (False,)  # per coordinate: is q_i an angle (rad)?
    periodic = (False,)  # per coordinate: are the dynamics 2 pi-periodic in q_i?
    # name -> Parameter(default, unit, meaning, low=..., high=..., admissible=...): a run
    # with a value outside ``admissible`` (positive, nonnegative or real) is refused.
    parameters = {
        "mass": Parameter(1.0, "kg", "moving mass m", 0.8, 1.2, admissible="positive"),
        "stiffness": Parameter(1.0, "N/m", "spring constant k", 0.8, 1.2, admissible="nonnegative"),
        "friction": Parameter(0.1, "N s/m", "damping c", 0.05, 0.15, admissible="nonnegative"),
    }
    # name -> Task(name, target q*, q0 box, qdot0 box, doc, cost): a box is one (low, high)
    # pair or one pair per coordinate, low == high fixes it; cost "likelihood" (L1 effort)
    # or "quadratic" (quadratic effort), see phbench.policy.costs.
    tasks = {
        "regulation": Task(
            "regulation", (0.0,), (-1.0, 1.0), (-1.0, 1.0), "regulate to rest", cost="likelihood"
        ),
        "setpoint": Task(
            "setpoint", (0.5,), (-1.0, 1.0), (0.0, 0.0), "hold q* = 0.5 m from rest"
        ),
    }

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0 / self.mass]])

    def potential(self, xp: Any, q: Any) -> Any:
        return 0.5 * self.stiffness * q[:, 0] ** 2

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[1.0]])

    def damping(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, [[self.friction]])


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [$cls]
''')

CONFTEST = """\
# The phbench contract kit: one test per check and case, over this package's plugins.
pytest_plugins = ["phbench.testing.plugin"]
"""

TEST = Template('''\
"""The plant's own physics, beside the contract kit's generic checks."""

import math

import numpy as np

from phbench import PortHamiltonian, constant_input_rollout, default_registry, time_grid


def test_undamped_period_is_two_pi_sqrt_m_over_k() -> None:
    """Without friction the oscillator returns to its start after T = 2 pi sqrt(m / k)."""
    registry = default_registry()
    system = registry.system("$name", mass=2.0, stiffness=0.5, friction=0.0)
    ph = PortHamiltonian(system, registry.reference_backend())
    period = 2 * math.pi * math.sqrt(2.0 / 0.5)
    ts = time_grid(period, period / 1000)
    z0 = ph.backend.asarray([[0.3, 0.0]])
    traj = constant_input_rollout(ph, ts)(z0, ph.backend.asarray([[0.0]]))
    np.testing.assert_allclose(ph.backend.to_numpy(traj[-1]), [[0.3, 0.0]], atol=1e-8)
''')

SWEEP = Template("""\
# Constant-input rollouts of $name next to a built-in plant: 2 systems x 2 seeds = 4 runs.
#   phbench sweep sweep.yaml --workers 1 && phbench summary results/$name-sweep
name: $name-sweep
experiment: {kind: simulate}
base:
  system: {name: $name, parameters: sample}
  task: regulation
  backend: {name: torch, dtype: float64}
  options: {batch: 2, horizon: 1.0, dt: 0.01}
sweep:
  grid:
    base.system.name: [$name, torsional]
  seeds: [0, 1]
""")

README = Template("""\
# $dist

A phbench system plugin: the plant `$name` (module `$module.py`).

    pip install -e .               # registers the entry point
    phbench list                   # shows: system  $name  $dist ...
    phbench check-plugin $name     # the contract kit: a pass/fail table
    pytest                         # the same kit, one test per case, and tests/test_$name.py
    phbench sweep sweep.yaml --workers 1
""")


def class_name(name: str) -> str:
    """``my_plant`` -> ``MyPlant``."""
    return "".join(part.capitalize() for part in name.split("_") if part)


def skeleton(name: str) -> dict[str, str]:
    """Relative path -> text of every file of the package ``phbench-<name>``."""
    if not NAME_PATTERN.match(name):
        raise PhbenchError(
            f"plugin name {name!r} must be lower case letters, digits and _ , starting "
            "with a letter (it becomes a module name and a config value)"
        )
    values = {
        "name": name,
        "cls": class_name(name),
        "dist": f"phbench-{name.replace('_', '-')}",
        "module": f"phbench_{name}",
    }
    return {
        "pyproject.toml": PYPROJECT.substitute(values),
        f"{values['module']}.py": MODULE.substitute(values),
        "tests/conftest.py": CONFTEST,
        f"tests/test_{name}.py": TEST.substitute(values),
        "sweep.yaml": SWEEP.substitute(values),
        "README.md": README.substitute(values),
    }


def write_skeleton(name: str, parent: Path) -> Path:
    """Write the package into ``parent/phbench-<name>`` (which must not exist); returns it."""
    files = skeleton(name)
    folder = parent / f"phbench-{name.replace('_', '-')}"
    if folder.exists():
        raise PhbenchError(f"{folder} already exists; choose another name or --dir")
    for relative, text in files.items():
        path = folder / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return folder
