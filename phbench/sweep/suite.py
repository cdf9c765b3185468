"""A standard suite: the versioned tasks that every controller is scored on.

A suite folder (``configs/suite/v1``) holds ``suite.yaml`` and one sweep config per task::

    suite: 1                                    # the version
    baselines: [oes, pd_plus, eb_pbc, neural]   # the controllers every task sweeps
    tasks:
      - {config: torsional-swingup.yaml, title: Torsional pendulum swing-up}

Each task config sweeps ``base.options.controller`` over exactly the baselines in its
``grid`` (no ``zip`` block may name the controller: every controller gets the same
options), stores its runs at ``output: suite-vN/NAME`` and uses the training seeds that
every other task uses. Another controller's runs of a task are the same config with the
controller axis holding that controller alone (``SuiteTask.config_for``): the same plant,
task, options, seeds and test states, so its run ids differ from the baselines' by the
controller only. Run ids encode the whole spec, so the runs of another suite version (any
other setting) can never be taken for this version's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pydantic import Field, ValidationError

from phbench.errors import PhbenchError
from phbench.sweep.config import Strict, SweepConfig, describe, load_config, read_yaml
from phbench.sweep.expand import expand
from phbench.sweep.spec import RunSpec

MANIFEST = "suite.yaml"
CONTROLLER_AXIS = "base.options.controller"


class TaskEntry(Strict):
    config: str
    title: str


class SuiteFile(Strict):
    suite: int = Field(ge=1)
    baselines: list[str] = Field(min_length=1)
    tasks: list[TaskEntry] = Field(min_length=1)


@dataclass(frozen=True)
class SuiteTask:
    """One task of a suite.

    Attributes:
        name: the task config's ``name`` (``torsional-swingup``).
        title: a line for tables and pages.
        path: the task config file.
        config: the task config, sweeping the baselines.
    """

    name: str
    title: str
    path: Path
    config: SweepConfig

    def config_for(self, controllers: Sequence[str]) -> SweepConfig:
        """The task config with its controller axis holding ``controllers`` only."""
        grid = dict(self.config.sweep.grid or {}) | {CONTROLLER_AXIS: list(controllers)}
        sweep = self.config.sweep.model_copy(update={"grid": grid})
        return self.config.model_copy(update={"sweep": sweep})

    def runs(self, controllers: Sequence[str]) -> list[RunSpec]:
        """Every run of the task for ``controllers`` (plugins checked, one-line errors)."""
        return expand(self.config_for(controllers), str(self.path))

    def folder(self, results: Path) -> Path:
        """Where the task's runs lie under a results root (``results/suite-vN/NAME``)."""
        return self.config.output_folder(str(self.path), results)


@dataclass(frozen=True)
class Suite:
    """A suite version: its baselines and tasks (every task on the same seeds)."""

    version: int
    baselines: tuple[str, ...]
    tasks: tuple[SuiteTask, ...]
    folder: Path

    @property
    def seeds(self) -> list[int]:
        return list(self.tasks[0].config.sweep.seeds)


def _task(folder: Path, entry: TaskEntry, version: int, baselines: list[str]) -> SuiteTask:
    """The task of one manifest entry, its config checked against the suite's rules."""
    path = folder / entry.config
    if not path.is_file() or path.resolve().parent != folder.resolve():
        raise PhbenchError(f"{folder / MANIFEST}: tasks: {entry.config!r} is not a file here")
    config = load_config(path)
    grid = config.sweep.grid or {}
    if grid.get(CONTROLLER_AXIS) != baselines:
        raise PhbenchError(
            f"{path}: sweep.grid.{CONTROLLER_AXIS}: expected the suite's baselines {baselines}"
        )
    if any(CONTROLLER_AXIS in group for group in config.sweep.zip):
        raise PhbenchError(f"{path}: sweep.zip: the controller is swept in sweep.grid only")
    if config.output != f"suite-v{version}/{config.name}":
        raise PhbenchError(f"{path}: output: expected 'suite-v{version}/{config.name}'")
    return SuiteTask(config.name, entry.title, path, config)


def load_suite(folder: Path) -> Suite:
    """The suite in ``folder`` (its ``suite.yaml`` and task configs); one-line errors."""
    source = folder / MANIFEST
    if not source.is_file():
        raise PhbenchError(f"{folder}: no {MANIFEST} (not a suite folder)")
    try:
        manifest = SuiteFile.model_validate(read_yaml(source))
    except ValidationError as error:
        key, text = describe(error, SuiteFile)
        raise PhbenchError(f"{source}: {key or 'suite'}: {text}") from None
    tasks = tuple(
        _task(folder, entry, manifest.suite, manifest.baselines) for entry in manifest.tasks
    )
    names = [task.name for task in tasks]
    if len(set(names)) != len(names):
        raise PhbenchError(f"{source}: tasks: two tasks share a name ({names})")
    seeds = tasks[0].config.sweep.seeds
    for task in tasks[1:]:
        if task.config.sweep.seeds != seeds:
            raise PhbenchError(f"{task.path}: sweep.seeds: expected the suite's seeds {seeds}")
    return Suite(manifest.suite, tuple(manifest.baselines), tasks, folder)
