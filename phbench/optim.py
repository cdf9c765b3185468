"""Optimizer settings shared by every backend, and the interface of a training loop step.

``Adam`` and ``RAdam`` with coupled L2 weight decay (the gradient gets ``weight_decay *
theta`` added before the moment estimates: ``torch.optim.Adam(weight_decay=...)``, optax
``add_decayed_weights`` before ``scale_by_adam``), optionally with cosine annealing of the
learning rate from ``lr`` to ``final_lr`` over ``steps`` steps:

    lr_k = final_lr + (lr - final_lr) (1 + cos(pi k / steps)) / 2,

and optionally with the loss gradient g clipped to a global norm ``clip`` first,
g <- g min(1, clip / |g|) (|g| over every parameter; before the weight decay is added).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

from phbench.errors import PhbenchError

OPTIMIZERS = ("adam", "radam")


@dataclass(frozen=True)
class OptimizerSettings:
    """Attributes:
    name: ``adam`` or ``radam``.
    lr: initial learning rate.
    weight_decay: coefficient of the coupled L2 penalty.
    steps: number of steps of the cosine schedule (None: constant learning rate).
    final_lr: learning rate reached after ``steps`` steps of cosine annealing.
    clip: global-norm clipping threshold of the loss gradient (None: no clipping).
    """

    name: str = "adam"
    lr: float = 1e-3
    weight_decay: float = 1e-4
    steps: int | None = None
    final_lr: float = 1e-6
    clip: float | None = None

    def __post_init__(self) -> None:
        if self.name not in OPTIMIZERS:
            raise PhbenchError(
                f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.name!r}"
            )
        if not self.lr > 0:
            raise PhbenchError(f"learning rate must be positive, got {self.lr!r}")
        if self.weight_decay < 0:
            raise PhbenchError(f"weight decay must be >= 0, got {self.weight_decay!r}")
        if self.steps is not None and self.steps < 1:
            raise PhbenchError(f"schedule steps must be >= 1, got {self.steps!r}")
        if self.clip is not None and not self.clip > 0:
            raise PhbenchError(f"gradient clipping norm must be positive, got {self.clip!r}")


class Optimizer(ABC):
    """Minimises ``loss_fn(params, *batch)`` (a scalar) over ``params`` (a nested tree).

    A step whose loss or gradient has a non-finite entry changes nothing: parameters,
    moments and learning-rate schedule stay as they were, and ``skipped`` counts it. The
    caller sees the step in ``skipped`` and decides when to give up.

    Built with ``drop_rows`` (a loss that is the mean over the B rows of its batch,
    L = (1/B) sum_b l_b), such a step is first taken again row by row: the rows b whose
    l_b or gradient of l_b is not finite are left out, and the step uses the mean over the
    K kept rows, (1/K) sum_kept l_b and its gradient; ``dropped`` counts the rows left out.
    Only a step with no finite row (K = 0) is skipped. Rows are only recomputed on a step
    whose batch gradient is not finite, so a finite step costs what it did.

    Attributes:
        params: the current parameters (backend arrays, same structure as given).
        skipped: the steps so far that changed nothing (loss or gradient not finite).
        dropped: the rows left out so far (``drop_rows``; 0 without it).
    """

    params: Any
    skipped: int
    dropped: int

    @abstractmethod
    def step(self, *batch: Any) -> float:
        """One gradient step on the given batch; returns the loss before the update."""
