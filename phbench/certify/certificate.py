"""The stability certificate of a trained controller (paper Theorem 1), checked numerically.

``certify`` returns a tidy table, one row per check: ``check``, ``model`` (``design``: the
model the controller was trained on; ``true``: the plant), ``value``, ``at`` (JSON list of
the state z = (q, p), and t last where time matters, at which a maximum or minimum occurs;
empty otherwise), ``samples`` (how many points the value is taken over) and ``note``.

Checks (quantities of ``phbench.certify.quantities``; D and its samples of
``phbench.certify.domain``; rho the dissipation rate, by default the one the controller was
trained with):

- per model: ``equilibrium_offset`` ||z_d - z*||, ``gradient_norm`` ||grad H_d(z_d)||,
  ``hessian_min_eigenvalue`` (all eigenvalues in ``note``), ``strict_minimum`` (1 or 0,
  ``phbench.certify.equilibrium``);
- ``damping_min`` (design): min over (t, z) in [0, T] x D of the smallest eigenvalue of K;
  ``closed_loop_damping_at_equilibrium`` (true): min over t of the smallest eigenvalue of
  D + g K g^T at z_d;
- ``eps_diss`` (design), ``eps``, ``eps_G``, ``eps_R``, ``xi`` (true): maxima over
  [0, T] x D (the samples of ``phbench.certify.domain``, and for ``eps_diss`` its
  ``rest_samples`` too);
- ``bound`` r = sqrt((xi + eps_diss) / rho);
- ``certified_level`` c* (true): the largest sublevel set of H_d around z_d inside D, on
  the states of ``cover.cover_of`` (a lattice, or quasi-random states of D);
  ``certified_fraction``: the fraction of those states in it (``note``: "share estimated
  over S quasi-random states of D" for the latter);
- ``bound_level`` c_r: the smallest sublevel set of H_d containing the ball ||z - z_d|| <= r
  (max of H_d over the cover's states and ``SPHERE`` points of the sphere in the ball); note
  ``exceeds the certified set`` when c_r > c*;
- over the test episodes on the true plant (``test`` states of the evaluation's seed,
  ``eval_horizon`` s): ``held_fraction``, the fraction that enter the bound's sublevel set and
  stay there to the end (``note``: the mean entry time); ``counterexamples``, the number
  that start in the certified sublevel set and end outside it (``at``: the first one's
  initial state).

When the true H_d has no strict minimum at z_d (a saddle, say) no sublevel set around z_d
is a compact neighbourhood of it: the rows from ``certified_level`` on are replaced by one,
``certified_fraction`` 0 with note "no strict minimum of the closed-loop energy at z_d:
smallest Hessian eigenvalue L; no certificate".

A controller without passivity structure (``passive`` or ``injects_damping`` false) gets
one row, ``passivity``, value NaN, note ``not applicable: controller NAME has no passivity
structure``: no H_d or K is invented for it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from phbench.backend import time_grid
from phbench.certify.cover import Cover, cover_of
from phbench.certify.domain import DomainSettings, domain_of, rest_samples, samples, times
from phbench.certify.equilibrium import Equilibrium, equilibrium
from phbench.certify.quantities import Closed, closed_loop_damping, distance, pointwise
from phbench.control_helpers import periodic_flags
from phbench.controller import Controller
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.nn import tree_map
from phbench.policy.evaluation import closed_loop_states
from phbench.seeds import TEST_SEED
from phbench.simulate import sample_initial_states
from phbench.system import Task

CHUNK = 8192
SPHERE = 512
COLUMNS: tuple[str, ...] = ("check", "model", "value", "at", "samples", "note")


@dataclass(frozen=True)
class CertifySettings:
    """Attributes:
    domain: D and its sampling.
    rho: the dissipation rate of A5 (1/s-like units of the paper; > 0).
    test: test episodes of the held / counterexample checks.
    eval_horizon, eval_dt: their horizon and rk4 step (s).
    """

    domain: DomainSettings = field(default_factory=DomainSettings)
    rho: float = 1e-3
    test: int = 200
    eval_horizon: float = 5.0
    eval_dt: float = 0.02

    def __post_init__(self) -> None:
        if not self.rho > 0:
            raise PhbenchError(f"rho must be positive, got {self.rho!r}")
        if self.test < 1:
            raise PhbenchError(f"test must be >= 1, got {self.test!r}")


def _row(
    check: str, model: str, value: float, at: Any = None, samples: int = 1, note: str = ""
) -> dict[str, Any]:
    where = "" if at is None else json.dumps([round(float(x), 6) for x in np.ravel(at)])
    return {
        "check": check,
        "model": model,
        "value": float(value),
        "at": where,
        "samples": int(samples),
        "note": note,
    }


def _states(plant: PortHamiltonian, coordinates: np.ndarray) -> Any:
    """z = (q, M(q) qdot) on the plant's backend from (q, qdot) rows (B, 2n)."""
    n, backend = plant.n, plant.backend
    return plant.state(backend.asarray(coordinates[:, :n]), backend.asarray(coordinates[:, n:]))


def _coordinates(plant: PortHamiltonian, z: np.ndarray) -> np.ndarray:
    """(q, qdot) rows (B, 2n) of plant states z (B, 2n) (numpy)."""
    backend = plant.backend
    qdot = backend.to_numpy(plant.velocity(backend.asarray(z)))
    return np.concatenate([z[:, : plant.n], qdot], axis=-1)


def _energies(plant: PortHamiltonian, closed: Closed, z: Any) -> np.ndarray:
    """The true H_d (J) at backend states z, in chunks, numpy (B,)."""
    values = [
        plant.backend.to_numpy(closed.desired_energy(plant, z[start : start + CHUNK]))
        for start in range(0, z.shape[0], CHUNK)
    ]
    return np.concatenate(values)


def _equilibrium_rows(
    model: str, found: Equilibrium, target: np.ndarray, ph: PortHamiltonian
) -> list[dict[str, Any]]:
    eigenvalues = ", ".join(f"{value:.6g}" for value in found.eigenvalues)
    return [
        _row("equilibrium_offset", model, distance(ph, found.state[None], target)[0], found.state),
        _row("gradient_norm", model, found.gradient_norm, found.state),
        _row("hessian_min_eigenvalue", model, found.eigenvalues[0], found.state, note=eigenvalues),
        _row("strict_minimum", model, float(found.strict_minimum), found.state),
    ]


#: pointwise quantity -> (check, model, max or min)
EXTREMES = {
    "xi": ("xi", "true", max),
    "eps_diss": ("eps_diss", "design", max),
    "eps": ("eps", "true", max),
    "eps_g": ("eps_G", "true", max),
    "eps_r": ("eps_R", "true", max),
    "k_min": ("damping_min", "design", min),
}
Extreme = tuple[float, np.ndarray]


def _maxima(
    closed: Closed,
    plant: PortHamiltonian,
    domain_samples: np.ndarray,
    rest: np.ndarray,
    sample_times: np.ndarray,
    design_state: np.ndarray,
    rho: float,
) -> list[dict[str, Any]]:
    """Rows of the pointwise maxima (and the minimum of K) over times x samples; for
    ``eps_diss`` over times x (samples and the resting states ``rest`` (R, 2n)) too."""
    best = _extremes(closed, plant, domain_samples, sample_times, design_state, rho)
    count = len(domain_samples) * len(sample_times)
    counts = dict.fromkeys(EXTREMES, count)
    if len(rest):
        at_rest = _extremes(closed, plant, rest, sample_times, design_state, rho)
        best["eps_diss"] = _better(max, best["eps_diss"], at_rest["eps_diss"])
        counts["eps_diss"] += len(rest) * len(sample_times)
    return [
        _row(check, model, best[key][0], best[key][1], counts[key])
        for key, (check, model, _) in EXTREMES.items()
    ]


def _extremes(
    closed: Closed,
    plant: PortHamiltonian,
    points: np.ndarray,
    sample_times: np.ndarray,
    design_state: np.ndarray,
    rho: float,
) -> dict[str, Extreme]:
    """Quantity -> (its extreme over times x ``points`` (S, 2n), where: z and t)."""
    best: dict[str, Extreme] = {}
    for t in sample_times:
        for start in range(0, len(points), CHUNK):
            z = _states(plant, points[start : start + CHUNK])
            values = pointwise(closed, plant, float(t), z, design_state, rho)
            states = plant.backend.to_numpy(z)
            for key, (_, _, pick) in EXTREMES.items():
                column = getattr(values, key)
                index = int(np.argmax(column) if pick is max else np.argmin(column))
                candidate = (float(column[index]), np.append(states[index], t))
                best[key] = _better(pick, best.get(key), candidate)
    return best


def _better(pick: Any, current: Extreme | None, candidate: Extreme) -> Extreme:
    """``candidate`` where it is strictly beyond ``current`` by ``pick``, else ``current``."""
    if current is None or pick(candidate[0], current[0]) != current[0]:
        return candidate
    return current


def _episode_rows(
    closed: Closed,
    params: Any,
    plant: PortHamiltonian,
    cover: Cover,
    masks: dict[str, tuple[np.ndarray, float]],
    settings: CertifySettings,
) -> list[dict[str, Any]]:
    """``held_fraction`` and ``counterexamples`` over the test episodes on the plant
    (``params``: the controller's numpy parameters)."""
    backend = plant.backend
    ts = time_grid(settings.eval_horizon, settings.eval_dt)
    z0 = sample_initial_states(plant, closed.task, settings.test, TEST_SEED)
    states = closed_loop_states(
        closed.controller, params, plant, closed.design, closed.task, z0, ts
    )
    steps, count, width = states.shape
    flat = states.reshape(steps * count, width)
    energies = _energies(plant, closed, backend.asarray(flat))
    coordinates = _coordinates(plant, flat)

    def inside(name: str) -> np.ndarray:
        mask, level = masks[name]
        return cover.members(mask, coordinates, energies, level).reshape(steps, count)

    bound = inside("bound")
    held = bound[-1]
    outside_after = np.where(~bound, np.arange(steps)[:, None], -1).max(axis=0)
    entry = ts[np.clip(outside_after + 1, 0, steps - 1)][held]
    certified = inside("certified")
    broken = certified[0] & ~certified[-1]
    first = np.flatnonzero(broken)
    at = states[0, first[0]] if len(first) else None
    mean_entry = f"mean entry time {entry.mean():.3g} s" if held.any() else "none entered"
    return [
        _row("held_fraction", "true", held.mean(), samples=count, note=mean_entry),
        _row(
            "counterexamples",
            "true",
            broken.sum(),
            at,
            count,
            f"{int(certified[0].sum())} episodes start in the certified set",
        ),
    ]


def certify(
    controller: Controller,
    params: Any,
    plant: PortHamiltonian,
    design: PortHamiltonian,
    task: Task,
    settings: CertifySettings | None = None,
) -> pd.DataFrame:
    """The certificate table (see the module) of ``controller`` with numpy ``params``,
    trained on ``design``, on the true ``plant`` (both on one backend; float64 advised)."""
    settings = settings or CertifySettings()
    if not (controller.passive and controller.injects_damping):
        note = f"not applicable: controller {controller.name!r} has no passivity structure"
        return pd.DataFrame([_row("passivity", "true", np.nan, note=note)])
    backend = plant.backend
    closed = Closed(controller, tree_map(backend.asarray, params), design, task)
    found = _equilibria(closed, plant, design, task.target_state())
    rows: list[dict[str, Any]] = []
    for name, model in (("design", design), ("true", plant)):
        rows += _equilibrium_rows(name, found[name], task.target_state(), model)
    domain = domain_of(task, plant.n, settings.domain)
    sample_times = times(settings.domain)
    design_state = found["design"].state
    rows += _maxima(
        closed,
        plant,
        samples(domain, settings.domain),
        rest_samples(domain, design_state, periodic_flags(design)),
        sample_times,
        design_state,
        settings.rho,
    )
    z_d = found["true"].state
    damping = _equilibrium_damping(closed, plant, z_d, sample_times)
    rows.append(_row("closed_loop_damping_at_equilibrium", "true", damping, z_d, len(sample_times)))
    value = {row["check"]: row["value"] for row in rows if row["model"] in ("true", "design")}
    bound = float(np.sqrt((value["xi"] + value["eps_diss"]) / settings.rho))
    rows.append(_row("bound", "true", bound, z_d))
    if not found["true"].strict_minimum:
        rows.append(_no_certificate_row(found["true"]))
    else:
        cover = cover_of(domain, settings.domain)
        rows += _sublevel_rows(closed, params, plant, cover, z_d, bound, settings)
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _equilibria(
    closed: Closed, plant: PortHamiltonian, design: PortHamiltonian, target: np.ndarray
) -> dict[str, Equilibrium]:
    """z_d and its Hessian on the ``design`` model and on the true ``plant``."""
    with plant.backend.no_graph():
        return {
            name: equilibrium(model, lambda z, m=model: closed.desired_energy(m, z), target)
            for name, model in (("design", design), ("true", plant))
        }


def _no_certificate_row(found: Equilibrium) -> dict[str, Any]:
    """``certified_fraction`` 0 where the true H_d has no strict minimum at z_d: no sublevel
    set of H_d around z_d is a compact neighbourhood, so nothing is certified."""
    note = (
        "no strict minimum of the closed-loop energy at z_d: smallest Hessian eigenvalue "
        f"{found.eigenvalues[0]:.3g}; no certificate"
    )
    return _row("certified_fraction", "true", 0.0, found.state, 0, note)


def _sublevel_rows(
    closed: Closed,
    params: Any,
    plant: PortHamiltonian,
    cover: Cover,
    z_d: np.ndarray,
    bound: float,
    settings: CertifySettings,
) -> list[dict[str, Any]]:
    """``certified_level``, ``certified_fraction``, ``bound_level`` and the episode rows, on
    the states of ``cover`` around the true equilibrium ``z_d`` (2n,)."""
    backend = plant.backend
    cover_z = _states(plant, cover.coordinates)
    energy = _energies(plant, closed, cover_z)
    count = len(energy)
    seed = int(cover.nearest(_coordinates(plant, z_d[None]))[0])
    certified_level = cover.largest_inside_level(energy, seed)
    certified = cover.component(energy, seed, certified_level)
    rows = [
        _row("certified_level", "true", certified_level, z_d, count),
        _row("certified_fraction", "true", certified.mean(), None, count, cover.share_note),
    ]
    bound_level = _bound_level(plant, closed, z_d, bound, backend.to_numpy(cover_z), energy)
    note = "exceeds the certified set" if bound_level > certified_level else ""
    rows.append(_row("bound_level", "true", bound_level, z_d, count + SPHERE, note))
    masks = {
        "certified": (certified, certified_level),
        "bound": (cover.component(energy, seed, bound_level), bound_level),
    }
    return rows + _episode_rows(closed, params, plant, cover, masks, settings)


def _equilibrium_damping(
    closed: Closed, plant: PortHamiltonian, z_d: np.ndarray, sample_times: np.ndarray
) -> float:
    """min over t of the smallest eigenvalue of D + g K(t, z_d) g^T on the plant."""
    backend = plant.backend
    point = backend.asarray(z_d[None])
    smallest = [
        np.linalg.eigvalsh(
            backend.to_numpy(
                closed_loop_damping(plant, point, closed.injected_damping(float(t), point))
            )
        )[0, 0]
        for t in sample_times
    ]
    return float(min(smallest))


def _bound_level(
    plant: PortHamiltonian,
    closed: Closed,
    centre: np.ndarray,
    radius: float,
    cover_z: np.ndarray,
    cover_energy: np.ndarray,
) -> float:
    """max H_d over the cover's states (``cover_z`` (S, 2n), ``cover_energy`` (S,)) and
    ``SPHERE`` sphere points within ``radius`` of z_d."""
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(SPHERE, len(centre)))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    sphere = centre[None] + radius * directions
    energies = [_energies(plant, closed, plant.backend.asarray(np.vstack([centre[None], sphere])))]
    near = distance(plant, cover_z, centre) <= radius
    energies.append(cover_energy[near])
    return float(np.concatenate(energies).max())
