"""What a model plugin provides: a learned model class of a plant, its settings, its traits.

A learned model stands in for the plant inside co-learning: it is fitted to trajectory
data of the true plant, and the controller is optimized on it. A model plugin is a
``LearnedModel`` subclass with

- ``name``: the plugin name (``model:`` in a config);
- ``structure``: the trait that says what the model carries (``phbench.core.STRUCTURES``):
  ``port_hamiltonian`` (it implements the four pH functions of ``phbench.System``:
  ``mass_inv``, ``potential``, ``input_matrix``, ``damping``), ``hamiltonian`` (a learned
  H(q, p): ``hamiltonian(xp, z)``, ``input_matrix`` and ``damping``) or ``vector_field``
  (only f(z, u): ``vector_field(xp, z, u)``). ``phbench.core.bind`` binds each to a backend;
  controllers ask the trait (``Controller.needs_structure``);
- ``Settings``: a frozen dataclass of its architecture, every field with a default;
  ``make_settings(hidden, **options)`` builds it from a config, ``hidden`` (the widths of
  every network) mapped by ``hidden_settings``;
- ``init_params(system, settings, seed)``: the initial parameter tree (numpy, the same
  numbers on every backend for a seed).

The state of every model is the plant's z = (q, p) (momentum observation) or, for a pH
model fitted to velocities, (q, p_theta) with p_theta = M_theta(q) qdot. A model is data of
shared compiled programs (``phbench.programs``): ``values`` are its weights,
``with_values`` rebinds them, ``program_key`` names what its programs close over.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from phbench.core import Structure
from phbench.errors import PhbenchError
from phbench.nn import ACTIVATIONS
from phbench.registry import DEFAULT_MODEL, Registry, default_registry
from phbench.system import System

Array = Any


class LearnedModel(ABC):
    """Base class of model plugins (see the module).

    Arguments:
        system: the true system: supplies n, m, ``periodic`` and ``angles`` (and whatever
            a model takes from it, e.g. the value of V at q = 0).
        settings: an instance of the class's ``Settings``.
        params: the parameter tree (numpy or backend arrays) from ``init_params``.
    """

    name: ClassVar[str]
    structure: ClassVar[Structure]
    Settings: ClassVar[type[Any]]
    #: the top-level keys every parameter tree of the class has (checked on construction)
    components: ClassVar[tuple[str, ...]] = ()

    def __init__(self, system: System, settings: Any, params: dict[str, Any]) -> None:
        missing = [name for name in self.components if name not in params]
        if missing:
            raise PhbenchError(f"parameters lack the component {missing[0]!r}")
        self.system = system
        self.settings = settings
        self.params = params
        self.n = system.n
        self.m = system.m
        self.periodic = system.periodic
        self.angles = system.angles
        #: V_true(0) (J), the value at q = 0 of the true potential: energy models anchor
        #: their energy there (the dynamics cannot see an additive offset).
        self.potential_at_zero = float(system.potential(np, np.zeros((1, system.n)))[0])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.system.name}, {self.settings!r})"

    # -- settings and parameters --------------------------------------------------------
    @classmethod
    def hidden_settings(cls, widths: tuple[int, ...]) -> dict[str, Any]:
        """The settings that ``hidden`` (the widths of every network) stands for."""
        return {"hidden": widths}

    @classmethod
    def make_settings(cls, hidden: tuple[int, ...] | None = None, **options: Any) -> Any:
        """``Settings`` from the widths of every network and named options; one line naming
        an option the model does not have."""
        known = [field.name for field in dataclasses.fields(cls.Settings)]
        for key in options:
            if key not in known:
                raise PhbenchError(
                    f"{key!r}: not a setting of model {cls.name!r} "
                    f"(its settings: {', '.join(known)})"
                )
        values = cls.hidden_settings(tuple(hidden)) if hidden is not None else {}
        values |= {key: tuple(v) if isinstance(v, list) else v for key, v in options.items()}
        try:
            return cls.Settings(**values)
        except TypeError as error:
            raise PhbenchError(f"model {cls.name!r}: {error}") from None

    @classmethod
    def file_settings(cls, raw: dict[str, Any]) -> Any:
        """``Settings`` from the JSON object a model file stores (``phbench.models.io``);
        a plugin whose settings grew overrides this to complete older files."""
        return cls.make_settings(**raw)

    @classmethod
    @abstractmethod
    def init_params(cls, system: System, settings: Any, seed: int) -> dict[str, Any]:
        """The initial parameters: a nested dict/list of numpy arrays drawn from ``seed``."""

    @classmethod
    def create(cls, system: System, settings: Any, seed: int) -> LearnedModel:
        """The model at its initial parameters for ``seed``."""
        return cls(system, settings, cls.init_params(system, settings, seed))

    def with_params(self, params: dict[str, Any]) -> LearnedModel:
        """The same model with other parameters (e.g. the traced ones inside a loss)."""
        return type(self)(self.system, self.settings, params)

    def momentum(self, xp: Any, q: Array, qdot: Array) -> Array:
        """p = M(q) qdot (B, n) of the TRUE system: how a task's initial states, set in
        velocities, are observed in momenta (the data's coordinates) for a model without a
        mass map of its own (``phbench.core.VectorField``, ``Hamiltonian``); a pH model
        uses its own M_theta instead."""
        mass_inv = self.system.mass_inv(xp, q)
        return xp.linalg.solve(mass_inv, qdot[:, :, None])[:, :, 0]

    # -- the model as data of a compiled program (phbench.programs) ----------------------
    @property
    def values(self) -> dict[str, Any]:
        """The weights: what a compiled program of this model traces."""
        return self.params

    def with_values(self, values: Mapping[str, Any]) -> LearnedModel:
        """The same model with traced weights (``phbench.programs.plant_program``)."""
        return self.with_params(dict(values))

    def program_key(self) -> tuple[Any, ...]:
        """What a compiled program of this model closes over besides its weights: the
        class, the settings and the true system it wraps (class and parameter values)."""
        system = self.system
        return (type(self), self.settings, *system.program_key(), tuple(system.values.items()))


@dataclass(frozen=True)
class NetworkSettings:
    """Architecture of a model made of plain MLPs (the ``Settings`` of such a plugin).

    Attributes:
        hidden: hidden layer widths of every network.
        activation: hidden activation of every network (output layers are linear); a model
            differentiated twice in training (an energy) needs a smooth one.
        coordinate_scale: a non-periodic q_i enters the networks as q_i / coordinate_scale
            (``coordinate_features``; default pi, so the +-2 pi task box maps to +-2).
    """

    hidden: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    coordinate_scale: float = math.pi

    def __post_init__(self) -> None:
        check_widths("hidden", self.hidden)
        if self.activation not in ACTIVATIONS:
            raise PhbenchError(
                f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}"
            )
        if not self.coordinate_scale > 0:
            raise PhbenchError(f"coordinate_scale must be positive, got {self.coordinate_scale!r}")

    def activations(self) -> list[str]:
        """The activation of every layer of one network: hidden ones, then linear."""
        return [self.activation] * len(self.hidden) + ["linear"]


@dataclass(frozen=True)
class ModelChoice:
    """What a run learns: a model plugin class and its settings.

    Attributes:
        factory: the ``LearnedModel`` subclass.
        settings: an instance of its ``Settings``.
    """

    factory: type[LearnedModel]
    settings: Any

    @classmethod
    def named(
        cls,
        name: str = DEFAULT_MODEL,
        hidden: tuple[int, ...] | None = None,
        registry: Registry | None = None,
        **options: Any,
    ) -> ModelChoice:
        """The model plugin ``name`` of the registry with ``make_settings(hidden, **options)``."""
        factory = (registry or default_registry()).model(name)
        return cls(factory, factory.make_settings(hidden, **options))

    @property
    def name(self) -> str:
        return self.factory.name

    @property
    def structure(self) -> Structure:
        return self.factory.structure

    def create(self, system: System, seed: int) -> LearnedModel:
        """The model of ``system`` at its initial parameters for ``seed``."""
        return self.factory.create(system, self.settings, seed)

    def of(self, system: System, params: dict[str, Any]) -> LearnedModel:
        """The model of ``system`` with the parameters ``params``."""
        return self.factory(system, self.settings, params)


def coordinate_features(
    xp: Any, q: Array, periodic: tuple[bool, ...], angles: tuple[bool, ...], scale: float
) -> Array:
    """Network inputs from q (B, n) -> (B, k): a periodic q_i as (cos q_i, sin q_i); a
    non-periodic angle (an elastic joint) as (q_i / scale, cos q_i, sin q_i); any other
    coordinate as q_i / scale."""
    columns = []
    for i, (is_periodic, is_angle) in enumerate(zip(periodic, angles, strict=True)):
        qi = q[:, i : i + 1]
        if not is_periodic:
            columns.append(qi / scale)
        if is_periodic or is_angle:
            columns += [xp.cos(qi), xp.sin(qi)]
    return xp.concat(columns, axis=-1)


def coordinate_feature_count(periodic: tuple[bool, ...], angles: tuple[bool, ...]) -> int:
    """Width k of ``coordinate_features``."""
    return sum(
        (0 if is_periodic else 1) + (2 if is_periodic or is_angle else 0)
        for is_periodic, is_angle in zip(periodic, angles, strict=True)
    )


def check_widths(name: str, widths: tuple[int, ...]) -> None:
    """One line unless ``widths`` are positive layer widths."""
    if not widths or any(int(w) < 1 for w in widths):
        raise PhbenchError(f"{name} must be positive widths, got {widths!r}")
