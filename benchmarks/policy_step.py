"""One ``oes`` policy-training step against the FLOP bound measured in the run.

Torsional swing-up on the exact plant, ``oes`` at the seed's sizes (64-wide networks,
K*(t, z)), rk4 at dt 0.02 s over 3 s (150 steps), eta 1e-2, dissipation regularizer on,
float32: one Adam step of ``PolicyObjective`` per backend, shards, batch and gradient
(direct backprop or the adjoint), the first (compiling) one and ``--steps`` after it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from functools import cache, partial
from typing import Any

import numpy as np
import torch

from benchmarks.harness import (
    SHARDS_NOTE,
    Timing,
    benchmark_parser,
    library_cases,
    make_backend,
    start,
    start_jax_with_cpu_devices,
    time_call,
)
from benchmarks.roofline import BOUND_NOTE, UNROLLED_NOTE, bound_columns, unrolled_costs
from phbench import PortHamiltonian, default_registry
from phbench.controller import split_constants
from phbench.nn import tree_map
from phbench.optim import OptimizerSettings
from phbench.policy.costs import CostSettings
from phbench.policy.training import PolicyObjective, PolicySettings

BENCHMARK = "policy-step"
HORIZON_S = 3.0
DT = 0.02
COLUMNS = (
    "backend", "shards", "batch", "gradient", "first_step_s", "median_step_s", "min_step_s",
    "max_step_s", "gflop", "gbytes", "peak_gflops", "bound_s", "ratio",
)  # fmt: skip


def objective_and_loss(
    backend_name: str, batch: int, adjoint: bool, shards: int = 1, horizon: float = HORIZON_S
) -> tuple[Any, Any, Any]:
    """(objective, loss(params, z0), initial trainable parameters) on ``backend_name``."""
    registry = default_registry()
    backend = make_backend(backend_name, "float32", shards)
    ph = PortHamiltonian(registry.system("torsional"), backend)
    task = ph.system.task("swingup")
    controller = registry.info("controller", "oes").factory()
    settings = PolicySettings(
        horizon=horizon, dt=DT, batch=batch, adjoint=adjoint,
        optimizer=OptimizerSettings(lr=3e-3), cost=CostSettings(eta=1e-2),
    )  # fmt: skip
    objective = PolicyObjective(controller, ph, task, settings)
    initial = controller.init_params(np.random.default_rng(0), ph, task)
    return (objective, *trainable_loss(objective, initial))


def trainable_loss(objective: PolicyObjective, initial: Any) -> tuple[Any, Any]:
    """(loss(trainable, z0), the trainable parameters on the backend) of ``objective`` from
    the controller parameters ``initial``: its fixed constants (``split_constants``) are
    closed over, the rest is what the optimizer updates."""
    params, constants = split_constants(objective.controller, initial)
    fixed = tree_map(objective.ph.backend.asarray, constants)

    def loss(trainable: Any, z0: Any) -> Any:
        return objective.loss({**trainable, **fixed}, z0)

    return loss, objective.ph.backend.parameters(params)


def loss_gradient(
    objective: PolicyObjective, loss: Callable[..., Any], params: Any
) -> tuple[Callable[..., Any], tuple[Any, ...], Any]:
    """(value_and_grad of ``loss`` on jax, its arguments: ``params`` and the objective's first
    batch of initial states, the backend): the program that FLOP counts and
    ``benchmarks.diagnostics.kernel_profile`` look at."""
    import jax

    return jax.value_and_grad(loss), (params, objective.initial_states(0)), objective.ph.backend


def gradient_step(
    batch: int, adjoint: bool, horizon: float = HORIZON_S
) -> tuple[Callable[..., Any], tuple[Any, ...], Any]:
    """``loss_gradient`` of the oes policy loss on jax from its initial trainable parameters."""
    return loss_gradient(*objective_and_loss("jax", batch, adjoint, horizon=horizon))


@cache
def step_costs(batch: int) -> dict[str, float]:
    """XLA's costs of the loss-and-gradient step (direct backprop) at ``batch``, every rk4
    step of the horizon counted; the same for every backend, shards and gradient."""

    def program(steps: int) -> tuple[Callable[..., Any], tuple[Any, ...], Any]:
        return gradient_step(batch, adjoint=False, horizon=steps * DT)

    return unrolled_costs(program, round(HORIZON_S / DT))


def timed_steps(
    objective: PolicyObjective, loss: Callable[..., Any], params: Any, steps: int
) -> tuple[float, list[float]]:
    """(the first, compiling, optimizer step's wall time, those of ``steps`` steps after it)
    of Adam on ``loss`` from ``params``, each step on the objective's next batch of states."""
    optimizer = objective.ph.backend.optimizer(loss, params, objective.settings.optimizer)
    batches = [objective.initial_states(k) for k in range(steps + 1)]
    times = [time_call(partial(optimizer.step, z0)) for z0 in batches]
    return times[0], times[1:]


def run_case(
    backend_name: str, shards: int, batch: int, gradient: str, steps: int
) -> dict[str, Any]:
    """One row: the first step, the timed steps after it, against the bound."""
    objective, loss, params = objective_and_loss(backend_name, batch, gradient == "adjoint", shards)
    first, times = timed_steps(objective, loss, params, steps)
    timing = Timing.of(times)
    row = {
        "backend": backend_name, "shards": shards, "batch": batch, "gradient": gradient,
        "first_step_s": first, "median_step_s": timing.median, "min_step_s": timing.minimum,
        "max_step_s": timing.maximum,
    }  # fmt: skip
    return row | bound_columns(step_costs(batch), "float32", timing.median)


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.policy_step")
    parser.add_argument("--backends", nargs="+", default=["jax", "torch"])
    parser.add_argument("--batches", nargs="+", type=int, default=[256, 32])
    parser.add_argument("--gradients", nargs="+", default=["backprop", "adjoint"])
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--shards", nargs="+", type=int, default=[1, 2], help="jax rows")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    args = run.args
    torch.set_num_threads(1)
    start_jax_with_cpu_devices(max(args.shards))
    rows = [
        run_case(backend, shards, batch, gradient, args.steps)
        for backend in args.backends
        for shards, _ in library_cases(backend, args.shards, [1])
        for batch in args.batches
        for gradient in args.gradients
    ]
    run.write(
        BENCHMARK, "Policy step", rows, COLUMNS,
        "oes, torsional swing-up, exact plant, float32, rk4 dt 0.02 s over 3 s, eta 1e-2, "
        f"regularizer on, Adam; median of {args.steps} steps after the first (compiling) one; "
        f"torch on 1 thread; {SHARDS_NOTE}",
        UNROLLED_NOTE,
        BOUND_NOTE,
    )  # fmt: skip


if __name__ == "__main__":
    main()
