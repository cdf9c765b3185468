"""Fitting a learned model (any ``phbench.LearnedModel``) to trajectory data: minibatch
Adam/RAdam with early stopping.

The algorithm is the same on every backend (only ``Backend`` calls are used):

1. Split the trajectories at random (PCG64 from ``seed``) into training and validation
   sets, ``validation_fraction`` of them (at least one) for validation.
2. Training examples: for ``loss = "derivative"`` every sample (z, zdot, u) of the
   training trajectories; for ``loss = "rollout"`` every window of ``rollout_steps + 1``
   consecutive samples (see ``phbench.models.losses``).
3. Each epoch shuffles the examples and takes floor(S / b) minibatches of exactly b =
   min(batch_size, S) examples (the ragged rest is dropped), so every step has one shape
   and JAX compiles the step once. The loss is the minibatch mean of the per-example loss.
4. Optimizer: ``backend.optimizer`` with Adam or RAdam, coupled weight decay, cosine
   annealing from ``lr`` to ``final_lr`` over all steps (paper: lr 1e-3, weight decay
   1e-4, annealing to 1e-6).
5. After every epoch the validation loss (mean over every validation example, evaluated in
   chunks of b with the tail padded and the padding discarded) is computed; the parameters
   with the lowest one are kept. ``patience`` epochs without improvement end the fit
   (status ``early_stopped``); otherwise it runs all epochs (``completed``).
6. A step loss or validation loss that is not finite, or exceeds ``divergence_factor``
   times the first step's loss, ends the fit with status ``diverged`` and a message; no
   exception is raised, and the best parameters so far are returned.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from phbench.backend import METHODS, Backend
from phbench.core import bind
from phbench.errors import PhbenchError
from phbench.learned_model import LearnedModel
from phbench.models.data import Dataset
from phbench.models.losses import derivative_loss, rollout_loss
from phbench.nn import tree_map
from phbench.optim import OptimizerSettings
from phbench.progress import report_step
from phbench.seeds import stream

LOSSES: tuple[str, ...] = ("derivative", "rollout")
STATUSES: tuple[str, ...] = ("completed", "early_stopped", "diverged", "stopped")


@dataclass(frozen=True)
class TrainSettings:
    """Attributes:
    loss: ``derivative`` (derivative matching) or ``rollout`` (multi-step rollout).
    rollout_steps: K, solver steps per rollout window (``rollout`` only).
    method: the ODE solver of the rollout loss (``rk4`` or ``dopri5``).
    epochs: maximum number of passes over the training examples.
    batch_size: examples per minibatch.
    optimizer, lr, weight_decay, final_lr: see ``phbench.optim.OptimizerSettings``.
    validation_fraction: share of trajectories held out for validation, in (0, 1).
    patience: epochs without a better validation loss before stopping.
    divergence_factor: a loss above this multiple of the first loss counts as diverged.
    seed: seed of the split and of the shuffling.
    """

    loss: str = "derivative"
    rollout_steps: int = 5
    method: str = "rk4"
    epochs: int = 100
    batch_size: int = 256
    optimizer: str = "adam"
    lr: float = 1e-3
    weight_decay: float = 1e-4
    final_lr: float = 1e-6
    validation_fraction: float = 0.2
    patience: int = 20
    divergence_factor: float = 1e6
    seed: int = 0

    def __post_init__(self) -> None:
        if self.loss not in LOSSES:
            raise PhbenchError(f"loss must be one of {', '.join(LOSSES)}, got {self.loss!r}")
        if self.method not in METHODS:
            raise PhbenchError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        for name in ("rollout_steps", "epochs", "batch_size", "patience"):
            if getattr(self, name) < 1:
                raise PhbenchError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if not 0 < self.validation_fraction < 1:
            raise PhbenchError(
                f"validation_fraction must be in (0, 1), got {self.validation_fraction!r}"
            )
        if not self.divergence_factor > 1:
            raise PhbenchError(f"divergence_factor must be > 1, got {self.divergence_factor!r}")
        self.optimizer_settings(1)  # validates optimizer, lr, weight_decay

    def optimizer_settings(self, steps: int) -> OptimizerSettings:
        return OptimizerSettings(
            self.optimizer, self.lr, self.weight_decay, steps=steps, final_lr=self.final_lr
        )


@dataclass
class FitResult:
    """Attributes:
    status: ``completed``, ``early_stopped``, ``diverged`` or ``stopped`` (asked to by a
        progress sink, ``phbench.progress``: a timing calibration).
    message: one line saying why the fit ended.
    params: numpy parameter tree with the lowest validation loss seen.
    history: one row per epoch: ``epoch``, ``train_loss``, ``val_loss``, ``lr``,
        ``seconds`` (cumulative wall time).
    best_val_loss: the validation loss of ``params`` (inf if none was finite).
    seconds: wall time of the whole fit, compilation included.
    """

    status: str
    message: str
    params: Any
    history: pd.DataFrame
    best_val_loss: float
    seconds: float


Examples = tuple[np.ndarray, ...]


def split_indices(count: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(training, validation) trajectory indices; at least one of each."""
    if count < 2:
        raise PhbenchError(f"a fit needs at least 2 trajectories, got {count}")
    order = np.random.default_rng(seed).permutation(count)
    held = min(count - 1, max(1, round(fraction * count)))
    return np.sort(order[held:]), np.sort(order[:held])


def examples(data: Dataset, settings: TrainSettings) -> Examples:
    """The training examples of the loss, as numpy arrays with a leading example axis.

    ``derivative``: (z, zdot, u) of shapes (S, 2n), (S, 2n), (S, m).
    ``rollout``: (z, u) windows of shapes (S, K+1, 2n), (S, K, m).
    """
    _, steps, width = data.z.shape
    if settings.loss == "derivative":
        m = data.u.shape[-1]
        return (
            data.z.reshape(-1, width),
            data.zdot.reshape(-1, width),
            data.u.reshape(-1, m),
        )
    k = settings.rollout_steps
    if k >= steps:
        raise PhbenchError(f"rollout_steps={k} needs trajectories longer than {steps} samples")
    starts = range(steps - k)
    z = np.concatenate([data.z[:, s : s + k + 1] for s in starts])
    u = np.concatenate([data.u[:, s : s + k] for s in starts])
    return z, u


def per_example_loss(
    model: LearnedModel, backend: Backend, settings: TrainSettings, dt: float, observation: str
) -> Callable[..., Any]:
    """``loss(params, *batch) -> (B,)``, the per-example loss of ``settings.loss``."""

    def loss(params: Any, *batch: Any) -> Any:
        ph = bind(model.with_params(params), backend)
        if settings.loss == "derivative":
            return derivative_loss(ph, *batch, observation)
        return rollout_loss(ph, *batch, dt, observation, settings.method)  # type: ignore[arg-type]

    return loss


def minibatches(size: int, batch: int, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Shuffled index sets of exactly ``batch`` examples; the ragged rest is dropped."""
    order = rng.permutation(size)
    for start in range(0, size - batch + 1, batch):
        yield order[start : start + batch]


def mean_loss(
    loss: Callable[..., Any], backend: Backend, params: Any, data: Examples, chunk: int
) -> float:
    """The mean per-example loss over all examples, in fixed-size chunks (tail padded)."""
    size = data[0].shape[0]
    total = 0.0
    with backend.no_graph():
        for start in range(0, size, chunk):
            index = np.arange(start, start + chunk) % size
            values = backend.to_numpy(loss(params, *(backend.asarray(a[index]) for a in data)))
            total += float(np.sum(values[: min(chunk, size - start)]))
    return total / size


def fit(
    model: LearnedModel, data: Dataset, backend: Backend, settings: TrainSettings | None = None
) -> FitResult:
    """Fit the model's parameters (``model.params``, numpy) to ``data``; see the module."""
    settings = settings or TrainSettings()
    if data.observation == "velocity" and model.structure != "port_hamiltonian":
        raise PhbenchError(
            f"velocity data needs a port_hamiltonian model to map qdot to p; model "
            f"{model.name!r} is {model.structure}"
        )
    start = time.perf_counter()
    train_index, val_index = split_indices(
        len(data), settings.validation_fraction, stream(settings.seed, "validation_split")
    )
    train = examples(data.subset(train_index), settings)
    val = examples(data.subset(val_index), settings)
    size = train[0].shape[0]
    batch = min(settings.batch_size, size)
    steps = settings.epochs * (size // batch)

    per_example = per_example_loss(model, backend, settings, data.dt, data.observation)

    def batch_loss(params: Any, *arrays: Any) -> Any:
        return backend.xp.mean(per_example(params, *arrays))

    optimizer = backend.optimizer(
        batch_loss, backend.parameters(model.params), settings.optimizer_settings(steps)
    )
    val_loss_fn = backend.jit(per_example)
    rng = np.random.default_rng(stream(settings.seed, "minibatches"))
    best_params = model.params
    best_val, best_epoch = math.inf, 0
    first_loss: float | None = None
    rows: list[dict[str, float]] = []
    status, message = "completed", f"ran all {settings.epochs} epochs"

    for epoch in range(1, settings.epochs + 1):
        losses = []
        for step, index in enumerate(minibatches(size, batch, rng), start=1):
            loss = optimizer.step(*(backend.asarray(a[index]) for a in train))
            first_loss = loss if first_loss is None else first_loss
            if not math.isfinite(loss) or loss > settings.divergence_factor * first_loss:
                status = "diverged"
                message = (
                    f"diverged at epoch {epoch}, step {step}: training loss {loss:.3g} "
                    f"(first loss {first_loss:.3g}, lr {settings.lr:g})"
                )
                break
            losses.append(loss)
        if status == "diverged":
            break
        val_loss = mean_loss(val_loss_fn, backend, optimizer.params, val, batch)
        rows.append(
            {
                "epoch": epoch,
                "train_loss": float(np.mean(losses)),
                "val_loss": val_loss,
                "lr": _cosine_lr(settings, epoch * (size // batch), steps),
                "seconds": time.perf_counter() - start,
            }
        )
        stop = report_step(epoch, settings.epochs, val_loss)
        if not math.isfinite(val_loss):
            status, message = "diverged", f"diverged at epoch {epoch}: validation loss {val_loss}"
            break
        if val_loss < best_val:
            best_val, best_epoch = val_loss, epoch
            best_params = backend.parameters_to_numpy(optimizer.params)
        elif epoch - best_epoch >= settings.patience:
            status = "early_stopped"
            message = (
                f"no better validation loss for {settings.patience} epochs (best {best_epoch})"
            )
            break
        if stop:
            status, message = "stopped", f"stopped after epoch {epoch} by its progress sink"
            break

    history = pd.DataFrame(rows, columns=["epoch", "train_loss", "val_loss", "lr", "seconds"])
    best_params = tree_map(np.asarray, best_params)
    return FitResult(status, message, best_params, history, best_val, time.perf_counter() - start)


def _cosine_lr(settings: TrainSettings, step: int, steps: int) -> float:
    """lr_k = final_lr + (lr - final_lr) (1 + cos(pi k / steps)) / 2."""
    fraction = min(step, steps) / steps
    spread = settings.lr - settings.final_lr
    return settings.final_lr + spread * (1 + math.cos(math.pi * fraction)) / 2
