"""Trajectory data sets for model learning: collection from a plant, schema, npz files.

Schema of a ``Dataset`` (plain numpy arrays, float64; N trajectories, T samples):

- ``t`` (T,): sample times in s, uniform with step dt, starting at 0;
- ``z`` (N, T, 2n): the observed state; ``observation = "momentum"``: z = (q, p) (rad,
  kg m^2/s), the plant's own state; ``"velocity"``: z = (q, qdot) (rad, rad/s), as a
  sensor sees it (the paper's setting, where p is not measured);
- ``zdot`` (N, T, 2n): its time derivative at the same samples, (qdot, pdot) or
  (qdot, qddot), from the plant's vector field (not finite differences);
- ``u`` (N, T, m): the input applied at each sample (held constant over the following
  interval of length dt: zero-order hold).

Optional Gaussian measurement noise (standard deviation ``noise_std``, the same for every
channel) is added to z and zdot after collection; u is exact.

Step-excited data (``step_excitation``): N initial states from a task's distribution, each
rolled out under every constant input of ``input_levels(m)``: for m = 1 the five levels
u in {-2, -1, 0, 1, 2}; for m > 1 every channel independently over the five levels, the
full grid of 5^m input vectors (25 for the two-link pendulum). The result has
N * 5^m trajectories, ordered initial state major, input minor.

Files are ``.npz`` with the arrays above plus ``observation`` (a 0-d string); they are read
with ``np.load(allow_pickle=False)`` (``phbench.input_files.read_npz``) and checked against the
schema, one line naming the file for any problem.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from phbench.backend import Method, time_grid
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError
from phbench.input_files import array_of, read_npz, text_of
from phbench.programs import plant_program
from phbench.seeds import stream
from phbench.simulate import held_step, sample_initial_states
from phbench.system import Task

Array = Any
Policy = Callable[[Array, Array], Array]
OBSERVATIONS: tuple[str, ...] = ("momentum", "velocity")
STEP_LEVELS: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)
DATASET = "dataset"


@dataclass(frozen=True)
class Dataset:
    """Trajectories in the schema of the module docstring."""

    t: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    u: np.ndarray
    observation: str = "momentum"

    def __post_init__(self) -> None:
        if self.observation not in OBSERVATIONS:
            raise PhbenchError(
                f"observation must be one of {', '.join(OBSERVATIONS)}, got {self.observation!r}"
            )
        count, steps, width = self.z.shape
        if self.t.shape != (steps,) or self.zdot.shape != self.z.shape:
            raise PhbenchError(f"dataset shapes disagree: t {self.t.shape}, z {self.z.shape}")
        if self.u.shape[:2] != (count, steps) or width % 2:
            raise PhbenchError(f"dataset shapes disagree: z {self.z.shape}, u {self.u.shape}")

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def __len__(self) -> int:
        return self.z.shape[0]

    def subset(self, index: np.ndarray) -> Dataset:
        """The trajectories at ``index`` (an integer array over N)."""
        return Dataset(self.t, self.z[index], self.zdot[index], self.u[index], self.observation)


def input_levels(m: int, levels: tuple[float, ...] = STEP_LEVELS) -> np.ndarray:
    """Every channel independently over ``levels``: the (len(levels)^m, m) grid."""
    return np.asarray(list(itertools.product(levels, repeat=m)), dtype=float)


def observe(ph: PortHamiltonian, z: Array, zdot: Array, observation: str) -> tuple[Array, Array]:
    """(z, zdot) of the pH state (q, p) -> the observed pair of the schema; (B, 2n) each.

    For ``velocity``: qdot = M^-1(q) p and qddot = M^-1(q) pdot + (d/dq (M^-1(q) p)) qdot,
    the last term by autodiff, one coordinate at a time.
    """
    if observation == "momentum":
        return z, zdot
    xp, n = ph.xp, ph.n
    q, p = ph.split(z)
    qdot, pdot = ph.split(zdot)
    mass_inv = ph.system.mass_inv(xp, q)
    rate = (mass_inv @ pdot[:, :, None])[:, :, 0]
    columns = []
    for i in range(n):

        def velocity_i(coords: Array, i: int = i) -> Array:
            # + 0 q_1 keeps a constant M^-1 on the autodiff graph (torch needs a path)
            return (ph.system.mass_inv(xp, coords) @ p[:, :, None])[:, i, 0] + 0.0 * coords[:, 0]

        columns.append(xp.sum(ph.backend.grad(velocity_i, q) * qdot, axis=-1))
    qddot = rate + xp.stack(columns, axis=-1)
    return xp.concat([q, qdot], axis=-1), xp.concat([qdot, qddot], axis=-1)


def collect(
    plant: PortHamiltonian,
    policy: Policy | Array,
    z0: Array,
    horizon: float,
    dt: float,
    *,
    method: Method = "rk4",
    observation: str = "momentum",
    noise_std: float = 0.0,
    seed: int = 0,
) -> Dataset:
    """Roll the plant out from z0 (B, 2n) under u = policy(t, z) and record the samples.

    The input is sampled at each t_k = k dt and held over [t_k, t_k+1) (zero-order hold);
    each interval is one ``method`` step of the plant's vector field. ``policy(t, z)``
    takes a scalar time and the batch (B, 2n) and returns (B, m); its step is compiled for
    this call. ``policy`` may instead be an array u (B, m), held over the whole rollout:
    that step is a shared program (``phbench.programs``, the plant's values traced), one
    compile for every plant of a class (and every learned model of an architecture).
    """
    if noise_std < 0:
        raise PhbenchError(f"noise_std must be >= 0, got {noise_std!r}")
    if observation not in OBSERVATIONS:
        raise PhbenchError(
            f"observation must be one of {', '.join(OBSERVATIONS)}, got {observation!r}"
        )
    backend = plant.backend
    ts = time_grid(horizon, dt)

    def sample(ph: PortHamiltonian, z: Array, u: Array) -> tuple[Array, Array, Array, Array]:
        """(observed z, observed zdot, u) at z and the state one held-input step later."""
        z_obs, zdot_obs = observe(ph, z, ph.dynamics(z, u), observation)
        return z_obs, zdot_obs, u, held_step(ph, z, u, dt, method)

    # one compiled step (jax: fixed shapes), looped on the host
    if callable(policy):
        step = backend.jit(lambda t, z: sample(plant, z, policy(t, z)))
    else:
        shared = plant_program(plant, (dt, method, observation), sample)
        step = lambda t, z: shared(z, policy)  # noqa: E731
    states, rates, inputs = [], [], []
    z = z0
    for t in ts:
        z_obs, zdot_obs, u, z = step(backend.asarray(t), z)
        states.append(backend.to_numpy(z_obs))
        rates.append(backend.to_numpy(zdot_obs))
        inputs.append(backend.to_numpy(u))
    dataset = Dataset(
        ts,
        np.stack(states, axis=1).astype(float),
        np.stack(rates, axis=1).astype(float),
        np.stack(inputs, axis=1).astype(float),
        observation,
    )
    return add_noise(dataset, noise_std, seed) if noise_std > 0 else dataset


def add_noise(dataset: Dataset, noise_std: float, seed: int) -> Dataset:
    """Gaussian measurement noise N(0, noise_std^2) on every entry of z and zdot."""
    rng = np.random.default_rng(seed)
    return Dataset(
        dataset.t,
        dataset.z + rng.normal(0.0, noise_std, dataset.z.shape),
        dataset.zdot + rng.normal(0.0, noise_std, dataset.zdot.shape),
        dataset.u,
        dataset.observation,
    )


def step_excitation(
    plant: PortHamiltonian,
    task: Task,
    count: int,
    *,
    horizon: float = 0.15,
    dt: float = 0.01,
    levels: tuple[float, ...] = STEP_LEVELS,
    seed: int = 0,
    **options: Any,
) -> Dataset:
    """``count`` initial states from ``task`` x every input of ``input_levels``, rolled out
    for ``horizon`` s at step ``dt`` (defaults: the paper's 0.15 s at 0.01 s).

    ``options`` go to ``collect`` (method, observation, noise_std).
    """
    if count < 1:
        raise PhbenchError(f"the number of initial states must be >= 1, got {count}")
    grid = input_levels(plant.m, levels)
    z0 = plant.backend.to_numpy(sample_initial_states(plant, task, count, seed))
    z0 = np.repeat(z0, len(grid), axis=0)
    u = plant.backend.asarray(np.tile(grid, (count, 1)))
    return collect(
        plant,
        u,
        plant.backend.asarray(z0),
        horizon,
        dt,
        seed=stream(seed, "measurement_noise"),
        **options,
    )


def save_dataset(path: Path, dataset: Dataset) -> None:
    """Write the dataset as an uncompressed ``.npz`` (no pickled objects)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        path,
        t=dataset.t,
        z=dataset.z,
        zdot=dataset.zdot,
        u=dataset.u,
        observation=np.asarray(dataset.observation),
    )


def load_dataset(path: Path) -> Dataset:
    """Read a dataset written by ``save_dataset``; one-line errors naming the file."""
    data = read_npz(path, DATASET)
    t = array_of(data, "t", 1, path, DATASET)
    z, zdot, u = (array_of(data, key, 3, path, DATASET) for key in ("z", "zdot", "u"))
    observation = text_of(data, "observation", path, DATASET)
    try:
        return Dataset(t, z, zdot, u, observation)
    except PhbenchError as error:
        raise PhbenchError(f"{path}: {error}") from None
