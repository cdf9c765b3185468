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
from phbench.simulate import sample_initial_states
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


# -- helpers shared by the plugins ------------------------------------------------------
SCALE_SAMPLES = 1024
SCALE_SEED = 0


def constants_on(controller: Controller, params: Any, ph: PortHamiltonian, task: Task) -> Any:
    """``params`` with its fixed constants (``Controller.constants``) computed again on the
    model ``ph``, the trained parameters unchanged: the constants ``init_params`` sets on
    ``ph`` (deterministic: ``input_scales`` draws from ``SCALE_SEED``). The co-learning
    loop calls it after every model update, so that a controller's units follow the
    current model instead of the warm-up one (a near-singular warm-up M^-1 once gave a
    momentum scale 70x too large for the whole run)."""
    if not controller.constants:
        return params
    fresh = controller.init_params(np.random.default_rng(SCALE_SEED), ph, task)
    trained, _ = split_constants(controller, params)
    _, constants = split_constants(controller, fresh)
    return {**trained, **constants}


def input_scales(ph: PortHamiltonian, task: Task) -> dict[str, np.ndarray]:
    """Normalisation constants of the controller networks, from ``SCALE_SAMPLES`` initial
    states z0 of the task drawn on the model ``ph`` (seed ``SCALE_SEED``):

    - ``q`` (n,): standard deviation of q_i (rad); a non-periodic q_i enters a network as
      q_i / s_q,i (periodic ones as cos q_i, sin q_i);
    - ``p`` (n,): standard deviation of p_i; p enters as p / s_p;
    - ``energy`` (): max H - min H over the samples (J), the unit of an added potential
      (only for a model with an energy);
    - ``torque`` (m,): standard deviation of (g^+ dH/dq)_i (the model's input units, N m
      for torques), the unit of a policy network's output. A model with only a vector
      field has no g or H: there the torque is the input that cancels the momentum rate
      of the unforced model, B^+ (-f_p(z, 0)) with B = [f_p(z, e_j) - f_p(z, 0)]_j (the
      input matrix of a control-affine model; for a pH model it would give g^+ (dH/dq +
      D dH/dp)).

    Zero spreads (a coordinate that the task never varies) are replaced by 1.
    """
    backend = ph.backend
    z0 = sample_initial_states(ph, task, SCALE_SAMPLES, SCALE_SEED)
    q, p = ph.split(z0)
    scales = {"q": backend.to_numpy(q).std(axis=0), "p": backend.to_numpy(p).std(axis=0)}
    if ph.structure == "vector_field":
        torque = backend.to_numpy(_drift_cancelling_input(ph, z0))
    else:
        energy = backend.to_numpy(ph.hamiltonian(z0))
        dh_dq = ph.split(ph.grad_hamiltonian(z0))[0]
        g = ph.system.input_matrix(ph.xp, q)
        torque = backend.to_numpy(left_pseudo_inverse_apply(ph.xp, g, dh_dq))
        scales["energy"] = np.asarray(energy.max() - energy.min())
    scales["torque"] = torque.std(axis=0)
    return {key: np.where(value > 0, value, 1.0) for key, value in scales.items()}


def _drift_cancelling_input(ph: Any, z: Array) -> Array:
    """B^+ (-f_p(z, 0)) (B, m) of a vector-field model (see ``input_scales``)."""
    xp, n, m = ph.xp, ph.n, ph.m
    zero = xp.zeros_like(z[:, :1]) * xp.zeros((1, m), dtype=z.dtype)
    drift = ph.dynamics(z, zero)[:, n:]
    eye = xp.eye(m, dtype=z.dtype)
    columns = [ph.dynamics(z, zero + eye[j][None, :])[:, n:] - drift for j in range(m)]
    return left_pseudo_inverse_apply(xp, xp.stack(columns, axis=-1), -drift)


def periodic_flags(ph: PortHamiltonian) -> tuple[bool, ...]:
    """Per coordinate, whether the model is 2 pi-periodic in q_i (``system.periodic``;
    a model that does not declare it is treated as non-periodic)."""
    return tuple(getattr(ph.system, "periodic", (False,) * ph.n))


def wrap_error(xp: Any, error: Array, periodic: tuple[bool, ...]) -> Array:
    """Wrap the periodic columns of an error (B, k) to (-pi, pi]; others unchanged.

    ``periodic`` may be shorter than k (the q-part of a state error): later columns
    are never wrapped.
    """
    columns = [
        xp.atan2(xp.sin(error[:, i]), xp.cos(error[:, i]))
        if i < len(periodic) and periodic[i]
        else error[:, i]
        for i in range(error.shape[1])
    ]
    return xp.stack(columns, axis=-1)


def configuration_features(xp: Any, q: Array, periodic: tuple[bool, ...], q_scale: Array) -> Array:
    """Network inputs from q (B, n): (cos q_i, sin q_i) for periodic q_i, else q_i / s_q,i
    (``q_scale`` (n,), from ``input_scales``)."""
    columns = []
    for i, flag in enumerate(periodic):
        columns += [xp.cos(q[:, i]), xp.sin(q[:, i])] if flag else [q[:, i] / q_scale[i]]
    return xp.stack(columns, axis=-1)


def configuration_width(periodic: tuple[bool, ...]) -> int:
    """Width of ``configuration_features``: n plus one per periodic coordinate."""
    return len(periodic) + sum(periodic)


def state_features(
    xp: Any, t: Array | None, z: Array, periodic: tuple[bool, ...], scales: Any
) -> Array:
    """Network inputs from (t, z): configuration features of q, then p / s_p, then t (s)
    if given (``scales`` from ``input_scales``).

    With no periodic coordinate this is the paper's (2n + 1)-dimensional (q, p, t).
    """
    n = len(periodic)
    parts = [configuration_features(xp, z[:, :n], periodic, scales["q"]), z[:, n:] / scales["p"]]
    if t is not None:
        parts.append(t * xp.ones_like(z[:, :1]))
    return xp.concat(parts, axis=-1)


def held_time(xp: Any, t: Array, z: Array, horizon: float | None) -> Array:
    """The time input (B, 1) of a law trained on [0, T]: min(t, T) for every row of z
    (B, 2n); t itself when ``horizon`` T is None. Beyond T the input is constant, so the
    law's gradient in t is zero there."""
    times = t * xp.ones_like(z[:, :1])
    if horizon is None:
        return times
    return xp.where(times > horizon, xp.full_like(times, horizon), times)


def state_width(periodic: tuple[bool, ...], with_time: bool) -> int:
    """Width of ``state_features``."""
    return configuration_width(periodic) + len(periodic) + int(with_time)


def target_error(xp: Any, ph: PortHamiltonian, q: Array, task: Task) -> Array:
    """q - q* (B, n), wrapped to (-pi, pi] in the periodic coordinates."""
    target = ph.backend.asarray(np.asarray(task.target_q, dtype=float))
    return wrap_error(xp, q - target, periodic_flags(ph))


def matvec(matrix: Array, vector: Array) -> Array:
    """Batched A x: (B, r, c) @ (B, c) -> (B, r)."""
    return (matrix @ vector[:, :, None])[:, :, 0]


def diagonal_matrices(xp: Any, diagonals: Array) -> Array:
    """Batched diag: (B, k) -> (B, k, k)."""
    eye = xp.eye(diagonals.shape[-1], dtype=diagonals.dtype)
    return diagonals[:, :, None] * eye


def left_pseudo_inverse_apply(xp: Any, matrix: Array, vector: Array) -> Array:
    """A^+ x = (A^T A)^-1 A^T x for full-column-rank A (B, r, c) and x (B, r): (B, c).

    With one column (c = 1, a single input channel) A^T A is a scalar per row and the solve
    is a division; a batched 1 x 1 ``solve`` costs an LU factorisation and two triangular
    solves per call (6.6 % of a compiled oes policy step's kernel time,
    ``benchmarks/kernel_profile.py``).
    """
    transpose = xp.matrix_transpose(matrix)
    gram, projected = transpose @ matrix, matvec(transpose, vector)
    if matrix.shape[-1] == 1:
        return projected / gram[:, :, 0]
    return xp.linalg.solve(gram, projected[:, :, None])[:, :, 0]


def gain_params(settings: ControllerSettings, proportional: int, derivative: int) -> Any:
    """Log-gains of a gain controller: kp = exp(log_kp) > 0 (k entries), kd likewise."""
    return {
        "log_kp": np.full(proportional, np.log(settings.kp)),
        "log_kd": np.full(derivative, np.log(settings.kd)),
    }


def quadratic_shaped_energy(z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
    """H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*), shape (B,), in J.

    The desired energy of the gain controllers: the natural potential cancelled and
    replaced by a quadratic one with diagonal Kp = diag(exp(log_kp)) at q*.
    """
    q, _ = ph.split(z)
    error = target_error(ph.xp, ph, q, task)
    spring = 0.5 * ph.xp.sum(ph.xp.exp(params["log_kp"]) * error**2, axis=-1)
    return ph.kinetic_energy(z) + spring


def quadratic_shaped_energy_rate(
    u: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
) -> Array:
    """dH_d/dt of ``quadratic_shaped_energy`` along f(z, u), shape (B,), in W.

    Without autodiff of H_d: H_d = H + 1/2 e^T Kp e - V, the power balance gives
    dH/dt = u^T y - dH/dp^T D dH/dp, and d(1/2 e^T Kp e - V)/dt = (Kp e - dV/dq) . dH/dp
    with dH/dp = qdot = M^-1 p (e = q - q* wrapped: de/dq = I).
    """
    xp = ph.xp
    q, p = ph.split(z)
    mass_inv = ph.system.mass_inv(xp, q)
    dh_dp = 0.5 * ((mass_inv + xp.matrix_transpose(mass_inv)) @ p[:, :, None])[:, :, 0]
    g = ph.system.input_matrix(xp, q)
    output = (xp.matrix_transpose(g) @ dh_dp[:, :, None])[:, :, 0]
    damping = ph.system.damping(xp, q)
    dissipation = xp.sum(dh_dp * (damping @ dh_dp[:, :, None])[:, :, 0], axis=-1)
    shaped = xp.exp(params["log_kp"]) * target_error(xp, ph, q, task) - potential_gradient(ph, q)
    return xp.sum(u * output, axis=-1) - dissipation + xp.sum(shaped * dh_dp, axis=-1)


def potential_gradient(ph: PortHamiltonian, q: Array) -> Array:
    """dV/dq of the model's potential, shape (B, n)."""
    return ph.backend.grad(lambda x: ph.system.potential(ph.xp, x), q)


class GainController(Controller):
    """Base of the fully actuated gain controllers (``pd_plus``, ``eb_pbc``): per-joint
    log-gains, H_d = 1/2 p^T M^-1 p + 1/2 (q - q*)^T Kp (q - q*) and its rate from the power
    balance. Subclasses implement ``control`` only."""

    passive = True
    injects_damping = True
    gain_parameters = True
    needs_full_actuation = True
    settings_used = frozenset({"kp", "kd"})

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        require_applicable(self, ph)
        return gain_params(self.settings, ph.n, ph.m)

    def desired_energy(self, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        return quadratic_shaped_energy(z, params, ph, task)

    def desired_energy_rate(
        self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task
    ) -> Array:
        """dH_d/dt along the closed loop, from the power balance (no autodiff of H_d)."""
        return quadratic_shaped_energy_rate(
            self.control(t, z, params, ph, task), z, params, ph, task
        )


def require_applicable(controller: Controller, ph: PortHamiltonian) -> None:
    """Raise the controller's ``refusal`` of the model ``ph``, if any."""
    reason = controller.refusal(ph.n, ph.m, ph.structure)
    if reason is not None:
        raise PhbenchError(reason)
