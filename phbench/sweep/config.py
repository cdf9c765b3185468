"""The sweep file: pydantic models, YAML loading and one-line errors.

A config names the sweep, the experiment kind, a ``base`` run and the axes to sweep::

    name: quick
    experiment: {kind: simulate}
    base:
      system: {name: planar, parameters: {mass: 1.0}}   # or parameters: sample
      task: swingup
      backend: {name: torch, dtype: float64}
      options: {horizon: 2.0, dt: 0.01}                 # validated by the kind
    sweep:
      grid: {base.system.parameters.mass: [0.5, 1.0]}
      zip: [{base.options.u: [0.0, 0.5], base.task: [regulation, swingup]}]
      random: {n: 3, seed: 0, params: {base.options.u: {distribution: uniform, low: 0, high: 1}}}
      seeds: [0, 1]

Every error is a ``PhbenchError`` of one line: ``FILE: dotted.key: what was expected``.
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from phbench import input_files
from phbench.backend import DTYPES
from phbench.errors import PhbenchError

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
DEFAULT_RESULTS = Path("results")
SWEEP_PREFIX = "base."

Number = Annotated[float, Field(allow_inf_nan=False)]


class Strict(BaseModel):
    """Unknown keys rejected, no type coercion (``"3"`` is not an int)."""

    model_config = ConfigDict(extra="forbid", strict=True)


class SystemConfig(Strict):
    name: str
    parameters: dict[str, Number] | Literal["sample"] = Field(default_factory=dict)


class BackendConfig(Strict):
    name: str = "torch"
    dtype: Literal[DTYPES] = "float64"  # type: ignore[valid-type]
    device: str = "cpu"


class BaseRunConfig(Strict):
    """One run before the axes apply; ``options`` are checked by the experiment kind."""

    system: SystemConfig
    task: str | None = None  # None: the system's task_by_default()
    backend: BackendConfig = Field(default_factory=BackendConfig)
    options: dict[str, Any] = Field(default_factory=dict)


class ExperimentConfig(Strict):
    kind: str = "simulate"
    module: str | None = None


class Uniform(Strict):
    distribution: Literal["uniform"]
    low: Number
    high: Number

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        if not self.low < self.high:
            raise ValueError(f"expected low < high, got low={self.low}, high={self.high}")
        return self


class LogUniform(Uniform):
    distribution: Literal["loguniform"]  # type: ignore[assignment]

    @model_validator(mode="after")
    def _positive(self) -> LogUniform:
        if not self.low > 0:
            raise ValueError(f"expected low > 0 for loguniform, got {self.low}")
        return self


class Choice(Strict):
    distribution: Literal["choice"]
    values: list[Any] = Field(min_length=1)


Distribution = Annotated[Uniform | LogUniform | Choice, Field(discriminator="distribution")]


class RandomAxis(Strict):
    n: int = Field(ge=1)
    seed: int = 0
    params: dict[str, Distribution] = Field(min_length=1)


class SweepAxes(Strict):
    grid: dict[str, list[Any]] | None = None
    zip: list[dict[str, list[Any]]] = Field(default_factory=list)
    random: RandomAxis | None = None
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1)

    @model_validator(mode="after")
    def _check(self) -> SweepAxes:
        if self.grid is not None and not self.grid:
            raise ValueError("grid: expected at least one key")
        for key, values in (self.grid or {}).items():
            if not values:
                raise ValueError(f"grid.{key}: expected a non-empty list of values")
        for index, group in enumerate(self.zip):
            lengths = {key: len(values) for key, values in group.items()}
            if not group or min(lengths.values()) == 0:
                raise ValueError(f"zip.{index}: expected keys with non-empty lists")
            if len(set(lengths.values())) > 1:
                shown = ", ".join(f"{key} has {n}" for key, n in lengths.items())
                raise ValueError(f"zip.{index}: expected lists of equal length ({shown})")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError("seeds: expected distinct seeds")
        return self

    def located_keys(self) -> list[tuple[str, str]]:
        """(dotted key, where it is set) for every swept key."""
        located = [(key, f"sweep.grid.{key}") for key in self.grid or {}]
        for index, group in enumerate(self.zip):
            located += [(key, f"sweep.zip.{index}.{key}") for key in group]
        if self.random is not None:
            located += [(key, f"sweep.random.params.{key}") for key in self.random.params]
        return located


class SweepConfig(Strict):
    name: str = Field(pattern=NAME_PATTERN)
    output: str | None = None
    experiment: ExperimentConfig = Field(default_factory=ExperimentConfig)
    base: BaseRunConfig
    sweep: SweepAxes = Field(default_factory=SweepAxes)

    def output_folder(self, source: str, results: Path = DEFAULT_RESULTS) -> Path:
        """``results/<name>`` or ``output`` (relative to ``results``), kept inside ``results``."""
        root = results.resolve()
        folder = (root / (self.output or self.name)).resolve()
        if folder == root or not folder.is_relative_to(root):
            raise PhbenchError(
                f"{source}: output: {self.output!r} is outside the results folder {str(results)!r} "
                "(expected a path inside it)"
            )
        return folder


def _annotation_model(annotation: Any) -> Any:
    """The model class inside an annotation (Optional, Annotated, dict values), or None."""
    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if origin is Annotated:
        return _annotation_model(typing.get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        for argument in typing.get_args(annotation):
            if (model := _annotation_model(argument)) is not None:
                return model
    return None


def _known_keys(model: type[BaseModel], location: tuple[Any, ...]) -> list[str]:
    """The keys a model accepts at ``location`` (for 'unknown key' messages)."""
    current: Any = model
    for part in location:
        field = current.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            return []
        current = _annotation_model(field.annotation)
        if current is None:
            return []
    return sorted(current.model_fields)


def format_location(location: tuple[Any, ...]) -> str:
    """``("base", "options", "horizon")`` -> ``base.options.horizon``.

    Union members that pydantic puts in the location (``dict[str,float]``) are left out.
    """
    return ".".join(str(part) for part in location if "[" not in str(part))


def _text(first: dict[str, Any], model: type[BaseModel], location: tuple[Any, ...]) -> str:
    kind, context = first["type"], first.get("ctx") or {}
    if kind == "extra_forbidden":
        known = _known_keys(model, location[:-1])
        return "unknown key" + (f" (expected one of: {', '.join(known)})" if known else "")
    if kind == "missing":
        return "required key is missing"
    if kind == "value_error":
        return str(first["msg"]).removeprefix("Value error, ")
    if kind == "union_tag_invalid":
        expected = context.get("expected_tags", "")
        return (
            f"expected {context.get('discriminator')} one of {expected}, got {context.get('tag')!r}"
        )
    if kind == "string_pattern_mismatch":
        return f"expected a string matching {context.get('pattern')}, got {first['input']!r}"
    text = re.sub(r"^Input should be", "expected", str(first["msg"]))
    return f"{text}, got {first['input']!r}"


def describe(error: ValidationError, model: type[BaseModel]) -> tuple[str, str]:
    """The first error of a pydantic validation: (dotted key, what was expected)."""
    first = error.errors(include_url=False)[0]
    location = tuple(first["loc"])
    key, text = format_location(location), _text(first, model, location)
    head, sep, rest = text.partition(": ")
    if first["type"] == "value_error" and sep and " " not in head:
        key, text = ".".join(filter(None, (key, head))), rest  # a validator named the key
    return key, text


def read_yaml(path: Path) -> dict[str, Any]:
    """The mapping in a YAML config file (``phbench.input_files.read_yaml``); one-line errors."""
    data = input_files.read_yaml(path, "config")
    if not isinstance(data, dict):
        raise PhbenchError(f"{path}: expected a mapping of keys at the top level")
    return data


def parse_config(data: dict[str, Any], source: str) -> SweepConfig:
    """Validate a loaded mapping; errors name ``source`` and the dotted key."""
    try:
        config = SweepConfig.model_validate(data)
    except ValidationError as error:
        key, text = describe(error, SweepConfig)
        raise PhbenchError(f"{source}: {key or 'config'}: {text}") from None
    for key, where in config.sweep.located_keys():
        if not key.startswith(SWEEP_PREFIX):
            raise PhbenchError(f"{source}: {where}: expected a key under 'base.'")
    return config


def load_config(path: Path) -> SweepConfig:
    """Read and validate a sweep file (structure only; ``expand`` checks plugins and values)."""
    return parse_config(read_yaml(path), str(path))
