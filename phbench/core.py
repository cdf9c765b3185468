"""The port-Hamiltonian core, written once for every system, learned model and backend.

For a system with M^-1(q), V(q), g(q), D(q) and state z = (q, p) in R^{2n} (paper eqs.
hamiltonian and ph-dynamics):

    H(q, p) = 1/2 p^T M^-1(q) p + V(q)
    f(z, u) = F grad H + G u,   F = [[0, I], [-I, -D(q)]],   G = [[0], [g(q)]]
    y       = G^T grad H = g^T dH/dp                 (passive output)
    d       = -grad H^T F grad H = dH/dp^T D dH/dp    (natural dissipation, >= 0)

and the power balance dH/dt = grad H . f(z, u) = u^T y - d holds for every z, u.

All functions are batched: z (B, 2n), u (B, m).

Learned models come with less structure (their plugin's ``structure`` trait, ``STRUCTURES``
from most to least): ``port_hamiltonian`` (M^-1, V, g, D: ``PortHamiltonian``),
``hamiltonian`` (a learned H(q, p) and g(q), D = 0: ``Hamiltonian``, the same f with
F = J) and ``vector_field`` (only f(z, u): ``VectorField``, no energy). ``bind`` gives
each its class; a controller asks ``structure`` whether the model carries what its law
uses.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from phbench.backend import Backend
from phbench.errors import PhbenchError
from phbench.shapes import check_system
from phbench.system import System, diagonal_matrix

Array = Any
Structure = Literal["port_hamiltonian", "hamiltonian", "vector_field"]
#: The structures from most to least: a model of one carries everything of the later ones.
STRUCTURES: tuple[Structure, ...] = ("port_hamiltonian", "hamiltonian", "vector_field")


def carries(structure: str, needed: str) -> bool:
    """Whether a model of ``structure`` carries what ``needed`` asks (at least as much)."""
    return STRUCTURES.index(structure) <= STRUCTURES.index(needed)  # type: ignore[arg-type]


class Bound:
    """A system or learned model bound to a backend: what every structure shares.

    Arguments:
        system: the system or model (``n``, ``m`` and its structure's functions).
        backend: the backend that owns arrays and autodiff.
    """

    structure: ClassVar[Structure]

    def __init__(self, system: Any, backend: Backend) -> None:
        self.system = system
        self.backend = backend
        self.xp = backend.xp
        self.n = system.n
        self.m = system.m

    def split(self, z: Array) -> tuple[Array, Array]:
        """z (B, 2n) -> q (B, n), p (B, n)."""
        return z[:, : self.n], z[:, self.n :]


class PortHamiltonian(Bound):
    """A system bound to a backend: energies, gradients and the vector field.

    Arguments:
        system: any object with ``n``, ``m`` and the four pH functions of q (a
            ``phbench.System``, or a learned model with the same methods).
        backend: the backend that owns arrays and autodiff.
    """

    structure: ClassVar[Structure] = "port_hamiltonian"

    def __init__(self, system: Any, backend: Backend) -> None:
        """Bind ``system``; a ``phbench.System`` whose four functions disagree with its n
        and m raises ``phbench.shapes.ShapeError`` (probed once per class and backend,
        ``phbench.shapes.check_system``)."""
        super().__init__(system, backend)
        if isinstance(system, System):
            check_system(system, backend)

    # -- energy -------------------------------------------------------------------------
    def kinetic_energy(self, z: Array) -> Array:
        """1/2 p^T M^-1(q) p, shape (B,)."""
        q, p = self.split(z)
        velocity = (self.system.mass_inv(self.xp, q) @ p[:, :, None])[:, :, 0]
        return 0.5 * self.xp.sum(p * velocity, axis=-1)

    def hamiltonian(self, z: Array) -> Array:
        """H(z), shape (B,), in J."""
        q, _ = self.split(z)
        return self.kinetic_energy(z) + self.system.potential(self.xp, q)

    def grad_hamiltonian(self, z: Array) -> Array:
        """grad_z H, shape (B, 2n), by the backend's autodiff."""
        return self.backend.grad(self.hamiltonian, z)

    # -- structure matrices -------------------------------------------------------------
    def system_matrix(self, q: Array) -> Array:
        """F(q) = J - R = [[0, I], [-I, -D(q)]], shape (B, 2n, 2n)."""
        xp = self.xp
        damping = self.system.damping(xp, q)
        eye = diagonal_matrix(xp, q, [1.0] * self.n)
        top = xp.concat([xp.zeros_like(damping), eye], axis=-1)
        bottom = xp.concat([-eye, -damping], axis=-1)
        return xp.concat([top, bottom], axis=-2)

    def full_input_matrix(self, q: Array) -> Array:
        """G(q) = [[0], [g(q)]], shape (B, 2n, m)."""
        g = self.system.input_matrix(self.xp, q)
        return self.xp.concat([self.xp.zeros_like(g), g], axis=-2)

    # -- dynamics -----------------------------------------------------------------------
    def dynamics(self, z: Array, u: Array) -> Array:
        """f(z, u) = F grad H + G u, shape (B, 2n)."""
        q, _ = self.split(z)
        grad_h = self.grad_hamiltonian(z)
        dh_dq, dh_dp = self.split(grad_h)
        damping = self.system.damping(self.xp, q)
        g = self.system.input_matrix(self.xp, q)
        qdot = dh_dp
        pdot = -dh_dq - (damping @ dh_dp[:, :, None])[:, :, 0] + (g @ u[:, :, None])[:, :, 0]
        return self.xp.concat([qdot, pdot], axis=-1)

    def passive_output(self, z: Array) -> Array:
        """y = G^T grad H = g(q)^T dH/dp, shape (B, m)."""
        q, _ = self.split(z)
        _, dh_dp = self.split(self.grad_hamiltonian(z))
        g = self.system.input_matrix(self.xp, q)
        return (self.xp.matrix_transpose(g) @ dh_dp[:, :, None])[:, :, 0]

    def natural_dissipation(self, z: Array) -> Array:
        """d = dH/dp^T D(q) dH/dp >= 0, shape (B,), in W."""
        q, _ = self.split(z)
        _, dh_dp = self.split(self.grad_hamiltonian(z))
        damping = self.system.damping(self.xp, q)
        return self.xp.sum(dh_dp * (damping @ dh_dp[:, :, None])[:, :, 0], axis=-1)

    def hamiltonian_rate(self, z: Array, u: Array) -> Array:
        """dH/dt along the flow, grad H . f(z, u), shape (B,). Equals u^T y - d."""
        return self.xp.sum(self.grad_hamiltonian(z) * self.dynamics(z, u), axis=-1)

    # -- coordinates --------------------------------------------------------------------
    def velocity(self, z: Array) -> Array:
        """qdot = M^-1(q) p, shape (B, n)."""
        q, p = self.split(z)
        return (self.system.mass_inv(self.xp, q) @ p[:, :, None])[:, :, 0]

    def momentum(self, q: Array, qdot: Array) -> Array:
        """p = M(q) qdot, solving M^-1(q) p = qdot; shape (B, n)."""
        mass_inv = self.system.mass_inv(self.xp, q)
        return self.xp.linalg.solve(mass_inv, qdot[:, :, None])[:, :, 0]

    def state(self, q: Array, qdot: Array) -> Array:
        """z = (q, M(q) qdot), shape (B, 2n)."""
        return self.xp.concat([q, self.momentum(q, qdot)], axis=-1)


class Hamiltonian(PortHamiltonian):
    """A model known by a Hamiltonian H(q, p) of any form and an input matrix g(q).

    ``system`` provides ``hamiltonian(xp, z)`` (B,), ``input_matrix(xp, q)`` (B, n, m),
    ``damping(xp, q)`` (B, n, n; zero for a conservative model) and ``momentum(xp, q,
    qdot)`` (B, n), the map from the task's velocities to momenta (``VectorField``). The
    vector field, passive output, dissipation and power balance are the pH ones
    (F = J - R), but there is no kinetic/potential split: qdot = dH/dp.
    """

    structure: ClassVar[Structure] = "hamiltonian"

    def kinetic_energy(self, z: Array) -> Array:
        raise PhbenchError("a Hamiltonian model has no kinetic/potential split")

    def hamiltonian(self, z: Array) -> Array:
        """H(z), shape (B,), the model's own."""
        return self.system.hamiltonian(self.xp, z)

    def velocity(self, z: Array) -> Array:
        """qdot = dH/dp, shape (B, n)."""
        return self.split(self.grad_hamiltonian(z))[1]

    def momentum(self, q: Array, qdot: Array) -> Array:
        """p (B, n) of the velocities qdot (B, n): the model's ``momentum`` map."""
        return self.system.momentum(self.xp, q, qdot)


class VectorField(Bound):
    """A model known only by its vector field f(z, u) = ``system.vector_field(xp, z, u)``:
    no energy, no passive output. z (B, 2n) = (q, p) in the plant's coordinates.

    Such a model has no mass map of its own; ``system.momentum(xp, q, qdot)`` maps the
    task's velocities to the momenta of its states (for a learned model, the true plant's:
    the task's initial states are set in velocities on the plant and observed in momenta,
    as the training data was; ``phbench.LearnedModel.momentum``).
    """

    structure: ClassVar[Structure] = "vector_field"

    def dynamics(self, z: Array, u: Array) -> Array:
        """f(z, u), shape (B, 2n)."""
        return self.system.vector_field(self.xp, z, u)

    def momentum(self, q: Array, qdot: Array) -> Array:
        """p (B, n) of the velocities qdot (B, n) (see the class)."""
        return self.system.momentum(self.xp, q, qdot)

    def state(self, q: Array, qdot: Array) -> Array:
        """z = (q, p(q, qdot)), shape (B, 2n)."""
        return self.xp.concat([q, self.momentum(q, qdot)], axis=-1)


_BOUND: dict[str, type[Any]] = {
    "port_hamiltonian": PortHamiltonian,
    "hamiltonian": Hamiltonian,
    "vector_field": VectorField,
}


def bind(system: Any, backend: Backend) -> Any:
    """A system or learned model bound to a backend, by its ``structure`` (a system
    without the attribute is port-Hamiltonian)."""
    return _BOUND[getattr(system, "structure", "port_hamiltonian")](system, backend)
