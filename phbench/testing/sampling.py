"""What the contract checks evaluate on, all drawn from fixed seeds so a failure reproduces.

- plants: the system with its default parameters, and ``PLANTS`` plants with every
  parameter that has a distribution drawn from it (``System.sample_parameters``);
- configurations q (K, n) and states z = (q, p) (K, 2n): every task's target z* = (q*, 0)
  and ``STATES`` draws from every task's initial-state distribution (p = M(q) qdot);
- inputs u ~ U(-2, 2), shape (K, m), in the plant's input units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from phbench.core import PortHamiltonian
from phbench.nn import tree_map
from phbench.simulate import sample_initial_states
from phbench.system import System, Task

Array = Any
PLANTS = 3
STATES = 24


@dataclass(frozen=True)
class Plant:
    """A system instance and how to name it in a message."""

    label: str
    system: System


def plants(factory: type[System], count: int = PLANTS) -> list[Plant]:
    """The default plant, then ``count`` plants drawn from the parameter distributions
    (none when no parameter has a distribution); draw k uses ``default_rng([0, k])``."""
    result = [Plant("default parameters", factory())]
    drawn = [key for key, spec in factory.parameters.items() if spec.has_distribution]
    for k in range(count if drawn else 0):
        values = factory.sample_parameters(np.random.default_rng([0, k]))
        shown = ", ".join(f"{key}={values[key]:.6g}" for key in drawn)
        result.append(Plant(f"drawn parameters {shown}", factory(**values)))
    return result


def ordered_tasks(system: System) -> list[Task]:
    """The system's tasks by name."""
    return [system.tasks[name] for name in sorted(system.tasks)]


def configurations(system: System, count: int = STATES, seed: int = 0) -> np.ndarray:
    """Every task's q* and ``count`` q ~ U(q_box) per task (``Task.q_limits``): (K, n)."""
    rng = np.random.default_rng(seed)
    rows = []
    for task in ordered_tasks(system):
        rows.append(np.asarray(task.target_q, dtype=float)[None])
        rows.append(rng.uniform(*task.q_limits(), size=(count, system.n)))
    return np.concatenate(rows)


def states(ph: PortHamiltonian, count: int = STATES, seed: int = 0) -> Array:
    """Every task's z* = (q*, 0) and ``count`` initial states per task: (K, 2n)."""
    xp = ph.xp
    rows = []
    for index, task in enumerate(ordered_tasks(ph.system)):
        rows.append(ph.backend.asarray(task.target_state()[None]))
        rows.append(sample_initial_states(ph, task, count, seed + index))
    return xp.concat(rows, axis=0)


def inputs(count: int, m: int, seed: int = 0) -> np.ndarray:
    """u ~ U(-2, 2), shape (count, m)."""
    return np.random.default_rng([seed, 1]).uniform(-2.0, 2.0, size=(count, m))


class Undamped:
    """A plant with its damping removed, D(q) = 0: the energy-conservation check's model
    (same n, m, tasks, M^-1, V and g)."""

    def __init__(self, system: System) -> None:
        self.system = system
        self.n, self.m, self.tasks = system.n, system.m, system.tasks

    def mass_inv(self, xp: Any, q: Array) -> Array:
        return self.system.mass_inv(xp, q)

    def potential(self, xp: Any, q: Array) -> Array:
        return self.system.potential(xp, q)

    def input_matrix(self, xp: Any, q: Array) -> Array:
        return self.system.input_matrix(xp, q)

    def damping(self, xp: Any, q: Array) -> Array:
        return xp.zeros_like(self.system.damping(xp, q))


def perturbed(tree: Any, seed: int, scale: float = 0.3) -> Any:
    """Controller parameters plus N(0, scale^2) noise on every entry, so that networks whose
    last layer starts at zero really act (the checks then hold for generic parameters)."""
    rng = np.random.default_rng([seed, 2])
    return tree_map(lambda leaf: leaf + scale * rng.standard_normal(np.shape(leaf)), tree)
