"""Expand a sweep config into resolved, hashed run specs.

The axes multiply: every grid key is a factor, every zip group one factor (its lists
advance together), the random axis one factor of ``n`` draws, and the seeds the last
factor. Each combination sets its dotted keys in ``base``; the result is validated again
(a swept value can be out of range), the plugins are looked up, ``parameters: sample``
is drawn from the system's distributions with the run's seed, and the kind's options
model fills in its defaults. Errors name the file and the key where the value came from.

Every option a config gives must change what some run computes
(``ExperimentOptions.unused_options``): two runs of different ids that differ only in
options they do not read are refused (one computation under two ids: ``hidden`` swept for
a gain controller), and so is an option of ``base`` that no run reads (``perturbation``
with ``paradigm: exact``). A value a single run ignores (a zip row) stays in its spec.
Every run that cannot be made is reported, one line per distinct problem, before the
sweep exits.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from typing import Any

import numpy as np
from pydantic import ValidationError

from phbench.dotted import set_dotted
from phbench.errors import PhbenchError
from phbench.experiments.base import ExperimentKind, OptionError, get_kind
from phbench.registry import Registry, default_registry
from phbench.sweep.config import (
    SWEEP_PREFIX,
    BaseRunConfig,
    Choice,
    LogUniform,
    RandomAxis,
    SweepConfig,
    describe,
)
from phbench.sweep.spec import RunSpec, code_versions, run_hash

#: Parameter draws use SeedSequence([seed, PARAMETER_STREAM]), apart from initial states.
PARAMETER_STREAM = 1

Point = dict[str, tuple[Any, str]]  # dotted key -> (value, where it was set)


def _draw(axis: RandomAxis) -> list[Point]:
    rng = np.random.default_rng(axis.seed)
    points: list[Point] = []
    for _ in range(axis.n):
        point: Point = {}
        for key, distribution in axis.params.items():
            if isinstance(distribution, Choice):
                value = distribution.values[int(rng.integers(len(distribution.values)))]
            elif isinstance(distribution, LogUniform):
                low, high = math.log(distribution.low), math.log(distribution.high)
                value = float(math.exp(rng.uniform(low, high)))
            else:
                value = float(rng.uniform(distribution.low, distribution.high))
            point[key] = (value, f"sweep.random.params.{key}")
        points.append(point)
    return points


def factors(config: SweepConfig, source: str) -> list[list[Point]]:
    """The axes as factors of the product (seeds excluded), each a list of points."""
    axes = config.sweep
    seen: dict[str, str] = {}
    for key, where in axes.located_keys():
        if key in seen:
            raise PhbenchError(f"{source}: {where}: already swept by {seen[key]}")
        seen[key] = where
    result: list[list[Point]] = [
        [{key: (value, f"sweep.grid.{key}")} for value in values]
        for key, values in (axes.grid or {}).items()
    ]
    for index, group in enumerate(axes.zip):
        length = len(next(iter(group.values())))
        result.append(
            [
                {key: (values[i], f"sweep.zip.{index}.{key}") for key, values in group.items()}
                for i in range(length)
            ]
        )
    if axes.random is not None:
        result.append(_draw(axes.random))
    return result


def column(key: str) -> str:
    """The ``runs`` column of a swept key: ``base.options.u`` -> ``experiment.options.u``."""
    key = key.removeprefix(SWEEP_PREFIX)
    return "experiment." + key if key.startswith("options.") else key


class _Resolver:
    """Turns one combination of swept values into a RunSpec, with located errors."""

    def __init__(self, config: SweepConfig, source: str, registry: Registry) -> None:
        self.config = config
        self.source = source
        self.registry = registry
        self.kind = self._kind()
        self.given = set(config.base.options)  # the options set in the file's base
        self.read: set[str] = set()  # those some run reads
        self.unread: dict[str, str] = {}  # why a run does not read one
        self.computations: dict[str, RunSpec] = {}  # spec without those -> first run

    def _kind(self) -> ExperimentKind:
        try:
            return get_kind(self.config.experiment.kind, self.config.experiment.module)
        except PhbenchError as error:
            raise PhbenchError(f"{self.source}: experiment.kind: {error}") from None

    def fail(self, key: str, message: str, point: Point) -> PhbenchError:
        """An error at dotted ``key`` (under base.), placed where its value was set."""
        for swept, (_, where) in point.items():
            if key == swept or key.startswith(swept + "."):
                return PhbenchError(f"{self.source}: {where + key[len(swept) :]}: {message}")
        return PhbenchError(f"{self.source}: {key}: {message}")

    def _base(self, point: Point) -> BaseRunConfig:
        tree = {"base": copy.deepcopy(self.config.base.model_dump(mode="python"))}
        for key, (value, where) in point.items():
            try:
                set_dotted(tree, key, value)
            except KeyError as error:
                raise PhbenchError(f"{self.source}: {where}: cannot set it, {error}") from None
        try:
            return BaseRunConfig.model_validate(tree["base"])
        except ValidationError as error:
            key, text = describe(error, BaseRunConfig)
            raise self.fail(SWEEP_PREFIX + key, text, point) from None

    def _lookup(self, kind: str, name: str, key: str, point: Point) -> tuple[str, str]:
        try:
            info = self.registry.info(kind, name)  # type: ignore[arg-type]
        except PhbenchError as error:
            raise self.fail(key, str(error), point) from None
        return info.distribution, info.version

    def _parameters(self, base: BaseRunConfig, seed: int, point: Point) -> dict[str, float]:
        factory = self.registry.info("system", base.system.name).factory
        if base.system.parameters == "sample":
            rng = np.random.default_rng([seed, PARAMETER_STREAM])
            return {key: float(v) for key, v in factory.sample_parameters(rng).items()}
        values = base.system.parameters
        for key, value in values.items():  # one at a time, so the error names the key
            try:
                factory(**{key: value})
            except PhbenchError as error:
                raise self.fail(f"base.system.parameters.{key}", str(error), point) from None
        return dict(factory(**values).values)

    def _options(
        self, base: BaseRunConfig, task: str, point: Point
    ) -> tuple[dict[str, Any], dict[str, str]]:
        """The run's options as they enter its spec, and those it does not read (why)."""
        try:
            options = self.kind.options.model_validate(base.options)
        except ValidationError as error:
            key, text = describe(error, self.kind.options)
            raise self.fail(".".join(filter(None, ("base.options", key))), text, point) from None
        factory = self.registry.info("system", base.system.name).factory
        try:
            options.check(factory, factory.tasks[task])
            options.check_backend(self.registry.info("backend", base.backend.name).factory)
        except OptionError as error:
            raise self.fail(f"base.options.{error.key}", str(error), point) from None
        except PhbenchError as error:
            raise self.fail("base.options", str(error), point) from None
        return options.spec_options(), options.unused_options()

    def _note_reads(self, unused: dict[str, str]) -> None:
        """Note which options of base a run that does not read ``unused`` reads
        (``unread_base_options`` refuses those no run reads)."""
        for name in self.given:
            if name in unused:
                self.unread.setdefault(name, unused[name])
            else:
                self.read.add(name)

    def unread_base_options(self) -> list[str]:
        """One error line per option of base that no resolved run reads."""
        return [
            f"{self.source}: base.options.{name}: no run of this sweep reads it: "
            f"{self.unread[name]}"
            for name in sorted(self.given - self.read)
            if name in self.unread
        ]

    def _refuse_duplicate(self, run: RunSpec, unused: dict[str, str], point: Point) -> None:
        """Refuse ``run`` when it computes what an earlier run of another id does: they
        differ only in options that neither reads (``unused``); the error names the first."""
        options = run.spec["experiment"]["options"]
        read = {key: value for key, value in options.items() if key not in unused}
        computation = json.dumps({**run.spec, "experiment": read}, sort_keys=True, default=str)
        earlier = self.computations.setdefault(computation, run)
        if earlier.run_id == run.run_id:
            return
        before = earlier.spec["experiment"]["options"]
        name = next(key for key in unused if options.get(key) != before.get(key))
        message = (
            f"{unused[name]}, so runs that differ only in it would compute the same "
            "thing under different ids"
        )
        raise self.fail(f"{SWEEP_PREFIX}options.{name}", message, point)

    def resolve(self, point: Point, seed: int) -> RunSpec:
        base = self._base(point)
        system_version = self._lookup("system", base.system.name, "base.system.name", point)
        backend_version = self._lookup("backend", base.backend.name, "base.backend.name", point)
        factory = self.registry.info("system", base.system.name).factory
        task = base.task if base.task is not None else factory.task_by_default()
        if task not in factory.tasks:
            known = ", ".join(sorted(factory.tasks))
            message = f"system {base.system.name!r} has no task {task!r} (known: {known})"
            raise self.fail("base.task", message, point)
        options, unused = self._options(base, task, point)
        self._note_reads(unused)
        spec = {
            "system": {
                "name": base.system.name,
                "parameters": self._parameters(base, seed, point),
            },
            "task": task,
            "backend": base.backend.model_dump(mode="json"),
            "experiment": {"kind": self.kind.name, "options": options},
            "seed": seed,
        }
        versions = code_versions(
            system_version, backend_version, (self.kind.name, self.kind.version)
        )
        swept = {column(key): value for key, (value, _) in point.items()}
        swept["seed"] = seed
        run = RunSpec(run_hash(spec, versions), spec, versions, swept, self.kind.module)
        self._refuse_duplicate(run, unused, point)
        return run


def expand(config: SweepConfig, source: str, registry: Registry | None = None) -> list[RunSpec]:
    """Every run of the sweep, in axis order; identical runs (same run_id) appear once.

    A ``PhbenchError`` lists every problem, one line each in the order found, a line that
    several runs share once with their count."""
    resolver = _Resolver(config, source, registry or default_registry())
    runs: dict[str, RunSpec] = {}
    problems: dict[str, int] = {}
    for combination in itertools.product(*factors(config, source), config.sweep.seeds):
        *points, seed = combination
        point: Point = {key: value for part in points for key, value in part.items()}
        try:
            run = resolver.resolve(point, seed)
        except PhbenchError as error:
            problems[str(error)] = problems.get(str(error), 0) + 1
            continue
        runs.setdefault(run.run_id, run)
    for line in resolver.unread_base_options():
        problems.setdefault(line, 1)
    if problems:
        raise PhbenchError(
            "\n".join(
                line + (f" ({count} runs)" if count > 1 else "") for line, count in problems.items()
            )
        )
    return list(runs.values())
