"""What a controller plugin provides: trainable parameters and a feedback law u(t, z).

A controller is written once against the array namespace ``xp`` of the backend and works
on ANY model bound to a backend in ``ph`` that carries the structure it needs
(``needs_structure``, ``phbench.core.STRUCTURES``): the passivity-based laws use the pH
functions (F, G, H, V, g and M^-1) of the true plant, a perturbed plant or a learned pH
model; a law that needs only the vector field f(z, u) applies to any learned model. Its
parameters are a nested dict/list tree created in numpy (the same numbers on every backend
for a seed) and converted by ``Backend.parameters``.

Shapes: t a scalar (s), z (B, 2n) = (q, p), u (B, m).

Passivity-based controllers (``passive = True``) also give their desired closed-loop energy
H_d(z) (J), used by the dissipation regularizer (paper eq. diss_regu) and by the passivity
checks (Lemma 1, eq. Hd-dot-lemma), and the damping K they inject (closed-loop damping
R + G K G^T), used by the stability certificates (``phbench.certify``).

Network controllers carry fixed normalisation constants in their parameter tree under the
keys listed in ``Controller.constants`` (``input_scales``): inputs in units of the spread of
the task's initial states, outputs in units of the plant's energy or torque. They are set
once by ``init_params`` from the model and are never optimized (``split_constants``), so a
stored parameter tree reproduces the controller exactly.

This module is the base class and its settings; the helpers that laws and networks share
(normalisation constants, network inputs, wrapped errors, the quadratic shaped energy) are
``phbench.control_helpers``, the base of the gain controllers ``phbench.gain_controller``.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal

import numpy as np

from phbench.core import PortHamiltonian, Structure, carries
from phbench.errors import PhbenchError
from phbench.shapes import check_input
from phbench.system import Task

Array = Any
Damping = Literal["tz", "z", "constant"]
DAMPINGS: tuple[str, ...] = ("tz", "z", "constant")


@dataclass(frozen=True)
class ControllerSettings:
    """Architecture and initial values of a controller (each plugin reads what it uses).

    Attributes:
        hidden: width of every hidden layer of the networks (64 in the paper).
        kappa: lower bound of the injected damping, K* >= kappa I (N m s/rad for a torque
            input); Lemma 1 needs kappa > 0.
        damping: the damping-injection variant of ``oes``: ``tz`` for K*(t, z), ``z`` for
            K*(z), ``constant`` for a constant diagonal K (the paper's damping ablation).
        kp, kd: initial per-joint gains of the gain controllers (``pd_plus``, ``eb_pbc``).
        energy_scale: the energy unit of the added potential of ``oes``, in units of the
            spread of H over the task's initial states (``input_scales``).
        time_horizon: the training horizon T (s) of a time-dependent law (``oes`` with
            K*(t, z)): its time input is t for t <= T and held at T beyond, so a law trained
            on [0, T] and evaluated longer keeps the gains it learned at T instead of
            extrapolating its network in t (``held_time``). None: t enters unbounded.
    """

    hidden: int = 64
    kappa: float = 0.01
    damping: Damping = "tz"
    kp: float = 1.0
    kd: float = 1.0
    energy_scale: float = 2.0
    time_horizon: float | None = None

    def __post_init__(self) -> None:
        if self.hidden < 1:
            raise PhbenchError(f"hidden width must be >= 1, got {self.hidden!r}")
        if not self.kappa > 0:
            raise PhbenchError(f"kappa must be positive, got {self.kappa!r}")
        if self.damping not in DAMPINGS:
            raise PhbenchError(
                f"damping must be one of {', '.join(DAMPINGS)}, got {self.damping!r}"
            )
        if not self.energy_scale > 0:
            raise PhbenchError(f"energy scale must be positive, got {self.energy_scale!r}")
        if not (self.kp > 0 and self.kd > 0):
            raise PhbenchError(f"initial gains must be positive, got kp={self.kp}, kd={self.kd}")
        if self.time_horizon is not None and not self.time_horizon > 0:
            raise PhbenchError(f"time horizon must be positive, got {self.time_horizon!r}")


#: Every field of ``ControllerSettings``: what a controller reads unless it says less.
SETTINGS_FIELDS: tuple[str, ...] = tuple(field.name for field in fields(ControllerSettings))


class Controller(ABC):
    """Base class of controller plugins.

    Subclasses set the class attributes and implement ``init_params`` and ``control`` (and
    ``desired_energy`` when passive); ``desired_energy_rate`` (autodiff of H_d) may be
    replaced by an equal closed form, which the tests compare with the autodiff one. The
    settings are fixed at construction, ``Controller(settings)``, because ``init_params``
    and ``control`` must agree on them (e.g. on kappa and the damping variant).

    Class attributes (the controller's traits: every step of a run asks these, never the
    plugin's name):
        name: the plugin name.
        passive: whether the closed loop is passive by construction with respect to
            ``desired_energy`` (on a fully actuated model).
        injects_damping: whether ``injected_damping`` gives the damping K of the closed
            loop (its passivity structure; the stability certificate needs it).
        gain_parameters: whether the parameters are the log-gains {log_kp (n,), log_kd (m,)}
            (trained from the best point of a gain grid, ``phbench.policy.baselines``, at a
            larger default learning rate).
        needs_full_actuation: whether the law or its guarantee needs m = n (it inverts g,
            or an arbitrary added potential must satisfy the matching condition).
        needs_structure: the least structure a design model must carry for the law
            (``port_hamiltonian``: M^-1, V, g, D; ``hamiltonian``: H and g;
            ``vector_field``: only f(z, u), any model).
        constants: top-level keys of the parameter tree that hold fixed constants (set by
            ``init_params``, never trained).
        settings_used: the ``ControllerSettings`` fields the law reads (default: all). A
            run refuses a swept or set option that names a field outside it (``hidden``
            for a gain controller), so that no two run ids compute the same controller.
    """

    name: ClassVar[str]
    passive: ClassVar[bool]
    injects_damping: ClassVar[bool] = False
    gain_parameters: ClassVar[bool] = False
    needs_full_actuation: ClassVar[bool] = False
    needs_structure: ClassVar[Structure] = "port_hamiltonian"
    constants: ClassVar[tuple[str, ...]] = ()
    settings_used: ClassVar[frozenset[str]] = frozenset(SETTINGS_FIELDS)

    @classmethod
    def refusal(cls, n: int, m: int, structure: Structure = "port_hamiltonian") -> str | None:
        """Why this controller does not apply to a design model with n degrees of freedom,
        m inputs and the given structure, or None when it does."""
        if cls.needs_full_actuation and m != n:
            return (
                f"controller {cls.name!r} needs a fully actuated plant (m = n), "
                f"got n = {n}, m = {m}"
            )
        if not carries(structure, cls.needs_structure):
            return (
                f"controller {cls.name!r} needs a {cls.needs_structure} design model, "
                f"got a {structure} one"
            )
        return None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Every ``control`` a subclass defines checks the shape of its first u
        (``shape_checked``)."""
        super().__init_subclass__(**kwargs)
        if "control" in cls.__dict__:
            cls.control = shape_checked(cls.__dict__["control"])  # type: ignore[method-assign]

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        self.settings = settings if settings is not None else ControllerSettings()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.settings!r})"

    def scalar_parameters(self) -> tuple[str, ...]:
        """Top-level keys of the trainable parameter tree that are scalar parameters (a gain
        or a constant damping per channel, not network weights), trained at the run's
        scalar learning rate (the seed's 0.1) instead of the network one. Default: both
        log-gains of a controller with ``gain_parameters``, nothing otherwise."""
        return ("log_kp", "log_kd") if self.gain_parameters else ()

    @abstractmethod
    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        """The initial parameters: a nested dict/list of numpy arrays."""

    @abstractmethod
    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        """The input u(t, z) of shape (B, m) for states z (B, 2n) of the model ``ph``."""

    def desired_energy(self, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        """The desired closed-loop energy H_d(z), shape (B,), for passive controllers."""
        raise PhbenchError(f"controller {self.name!r} is not passivity-based (no H_d)")

    def injected_damping(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """K (B, m, m), the damping the controller injects through the input port: the
        closed loop's damping is R + G K G^T, i.e. D + g K g^T on the momenta (N m s/rad)."""
        raise PhbenchError(f"controller {self.name!r} has no passivity structure (no K)")

    def desired_energy_rate(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """dH_d/dt = grad H_d . f(z, u(t, z)) along the closed loop of ``ph``, shape (B,)."""
        grad_hd = ph.backend.grad(lambda x: self.desired_energy(x, params, ph, task), z)
        field = ph.dynamics(z, self.control(t, z, params, ph, task))
        return ph.xp.sum(grad_hd * field, axis=-1)


#: the instance attribute that marks a controller object whose u has been checked
CHECKED_U = "_phbench_u_checked"


def shape_checked(law: Callable[..., Array]) -> Callable[..., Array]:
    """``law`` (a ``control`` method) that raises ``phbench.shapes.ShapeError``, naming the
    controller and (B, m), when the first u of a controller object has another shape than
    (B, m) for states z (B, 2n); later calls go straight to ``law`` (on JAX the first call
    is at trace time: compiled code never checks). The object is marked before its first
    call, so a ``control`` that calls ``super().control`` checks only its own u."""

    @functools.wraps(law)
    def control(self: Controller, t: Array, z: Array, params: Any, ph: Any, task: Task) -> Array:
        if self.__dict__.get(CHECKED_U):
            return law(self, t, z, params, ph, task)
        self.__dict__[CHECKED_U] = True
        try:
            u = law(self, t, z, params, ph, task)
            check_input(getattr(self, "name", type(self).__name__), u, z, ph.m)
        except BaseException:
            self.__dict__[CHECKED_U] = False
            raise
        return u

    return control


def split_constants(controller: Controller, params: Any) -> tuple[Any, Any]:
    """(trainable, constants): the parameter tree without and with only ``constants`` keys."""
    keys = controller.constants
    trainable = {key: value for key, value in params.items() if key not in keys}
    return trainable, {key: value for key, value in params.items() if key in keys}


def require_applicable(controller: Controller, ph: PortHamiltonian) -> None:
    """Raise the controller's ``refusal`` of the model ``ph``, if any."""
    reason = controller.refusal(ph.n, ph.m, ph.structure)
    if reason is not None:
        raise PhbenchError(reason)
