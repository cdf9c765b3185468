"""Optimizer settings shared by every backend, and the interface of a training loop step.

``Adam`` and ``RAdam`` with coupled L2 weight decay (the gradient gets ``weight_decay *
theta`` added before the moment estimates: ``torch.optim.Adam(weight_decay=...)``, optax
``add_decayed_weights`` before ``scale_by_adam``), optionally with cosine annealing of the
learning rate from ``lr`` to ``final_lr`` over ``steps`` steps:

    lr_k = final_lr + (lr - final_lr) (1 + cos(pi k / steps)) / 2,

with k clamped to ``steps`` (the rate stays at ``final_lr`` after the schedule ends), and
optionally with the loss gradient g clipped to a global norm ``clip`` first,
g <- g min(1, clip / |g|) (|g| over every parameter; before the weight decay is added).

Parameter groups: ``groups`` pairs a top-level key of the parameter tree with a learning
rate lr_g; every leaf under ``params[key]`` is trained at

    lr_{g,k} = lr_g lr_k / lr

(lr_g throughout without a schedule; with one, from lr_g down to lr_g final_lr / lr), every
other leaf at lr_k. Only the step size differs between groups: the clipping norm |g|, the
weight decay and the moment estimates are those of the whole tree, as without groups.
"""

from __future__ import annotations

import math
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
    groups: (top-level parameter key, learning rate) pairs: the leaves under that key are
        trained at that rate instead of ``lr`` (scheduled in proportion; module docstring).
    """

    name: str = "adam"
    lr: float = 1e-3
    weight_decay: float = 1e-4
    steps: int | None = None
    final_lr: float = 1e-6
    clip: float | None = None
    groups: tuple[tuple[str, float], ...] = ()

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
        keys = [key for key, _ in self.groups]
        for key, rate in self.groups:
            if not rate > 0:
                raise PhbenchError(
                    f"learning rate of parameter group {key!r} must be positive, got {rate!r}"
                )
            if keys.count(key) > 1:
                raise PhbenchError(f"parameter group {key!r} is given more than once")

    def lr_of(self, key: str) -> float:
        """lr_g, the initial learning rate of the leaves under top-level key ``key``
        (``lr`` for a key in no group)."""
        return dict(self.groups).get(key, self.lr)

    def learning_rate(self, step: int, key: str | None = None) -> float:
        """The learning rate of step ``step`` (from 0) for the leaves under ``key`` (None:
        the leaves in no group): lr_g lr_k / lr with lr_k the cosine schedule of the
        module docstring, k clamped to ``steps``; lr_g without a schedule."""
        rate = self.lr if key is None else self.lr_of(key)
        if self.steps is None:
            return rate
        cosine = (1.0 + math.cos(math.pi * min(step, self.steps) / self.steps)) / 2.0
        return rate * (self.final_lr + (self.lr - self.final_lr) * cosine) / self.lr

    def check_groups(self, params: Any) -> None:
        """Raise ``PhbenchError`` for a group key that is not a top-level key of the
        parameter tree ``params`` (a misspelt group would otherwise train at ``lr``)."""
        present = list(params) if isinstance(params, dict) else []
        for key, _ in self.groups:
            if key not in present:
                raise PhbenchError(
                    f"parameter group {key!r} is not a top-level parameter key "
                    f"(the keys are {', '.join(map(repr, present)) or 'none'})"
                )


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
