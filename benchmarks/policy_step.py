"""One ``oes`` policy-training step against the FLOP bound measured in the run.

Torsional swing-up on the exact plant, ``oes`` at the seed's sizes (64-wide networks,
K*(t, z)), rk4 at dt 0.02 s over 3 s, eta 1e-2, dissipation regularizer on, float32; one
Adam step of ``phbench.policy.training.PolicyObjective`` per backend, batch (256: the
paper's regime, 32: the overhead-bound one) and gradient (direct backprop or the adjoint).
Reported: the first (compiling) step, the median of ``--steps`` steps after it, XLA's FLOP
count of the jitted loss-and-gradient step with direct backprop, all 150 rk4 steps counted
(``benchmarks.roofline.steps_costs``; the same math on both backends), the bound = FLOPs /
the machine's best float32 matmul rate measured in the same run, and the ratio step /
bound. JAX rows run with ``shards`` 1 and 2 (``--shards``): 2 splits every step's batch
over two CPU devices (``JaxBackend(shards=2)``).

Usage::

    python -m benchmarks.policy_step [--backends jax torch] [--batches 256 32]
        [--gradients backprop adjoint] [--steps 3] [--shards 1 2] [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import provenance, start_jax_with_cpu_devices, write_results
from benchmarks.roofline import machine_peak, steps_costs, unrolled_odeint, xla_costs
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
    "backend",
    "shards",
    "batch",
    "gradient",
    "first_step_s",
    "median_step_s",
    "min_step_s",
    "max_step_s",
    "gflop",
    "gbytes",
    "peak_gflops",
    "bound_s",
    "ratio",
)


def objective_and_loss(
    backend_name: str, batch: int, adjoint: bool, shards: int = 1, horizon: float = HORIZON_S
) -> tuple[Any, Any, Any]:
    """(objective, loss(params, z0), initial trainable parameters) on ``backend_name``."""
    registry = default_registry()
    options = {"shards": shards} if backend_name == "jax" else {}
    ph = PortHamiltonian(
        registry.system("torsional"), registry.backend(backend_name, dtype="float32", **options)
    )
    task = ph.system.task("swingup")
    controller = registry.info("controller", "oes").factory()
    settings = PolicySettings(
        horizon=horizon,
        dt=DT,
        batch=batch,
        adjoint=adjoint,
        optimizer=OptimizerSettings(lr=3e-3),
        cost=CostSettings(eta=1e-2),
    )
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


def gradient_step(
    batch: int, adjoint: bool, horizon: float = HORIZON_S
) -> tuple[Callable[..., Any], tuple[Any, ...], Any]:
    """(value_and_grad of the oes policy loss on jax, its arguments: the initial trainable
    parameters and the first batch of initial states, the backend): the program that the
    FLOP count and ``benchmarks.kernel_profile`` look at."""
    import jax

    objective, loss, params = objective_and_loss("jax", batch, adjoint, horizon=horizon)
    return jax.value_and_grad(loss), (params, objective.initial_states(0)), objective.ph.backend


@cache
def step_costs(batch: int) -> dict[str, float]:
    """XLA's costs of the jitted loss-and-gradient step (direct backprop) at ``batch``,
    every one of the horizon's rk4 steps counted (``benchmarks.roofline.steps_costs``); the
    same for every backend, shards and gradient, so counted once per batch."""

    def count(steps: int) -> dict[str, float]:
        step, arguments, backend = gradient_step(batch, adjoint=False, horizon=steps * DT)
        with unrolled_odeint(backend):
            return xla_costs(step, *arguments)

    return steps_costs(count, round(HORIZON_S / DT))


def timed_steps(
    objective: PolicyObjective, loss: Callable[..., Any], params: Any, steps: int
) -> tuple[float, list[float]]:
    """(the first, compiling, optimizer step's wall time, those of ``steps`` steps after it)
    of Adam on ``loss`` from ``params``, each step on the objective's next batch of states."""
    optimizer = objective.ph.backend.optimizer(loss, params, objective.settings.optimizer)
    times = []
    for k in range(steps + 1):
        z0 = objective.initial_states(k)
        start = time.perf_counter()
        optimizer.step(z0)
        times.append(time.perf_counter() - start)
    return times[0], times[1:]


def run_case(
    backend_name: str, shards: int, batch: int, gradient: str, steps: int
) -> dict[str, Any]:
    objective, loss, params = objective_and_loss(backend_name, batch, gradient == "adjoint", shards)
    first, times = timed_steps(objective, loss, params, steps)
    costs = step_costs(batch)
    flops = costs["flops"]
    peak = machine_peak("float32")
    median = float(np.median(times))
    bound = flops / (peak * 1e9)
    return {
        "backend": backend_name,
        "shards": shards,
        "batch": batch,
        "gradient": gradient,
        "first_step_s": first,
        "median_step_s": median,
        "min_step_s": min(times),
        "max_step_s": max(times),
        "gflop": flops / 1e9,
        "gtranscendentals": costs["transcendentals"] / 1e9,
        "gbytes": costs["bytes accessed"] / 1e9,
        "peak_gflops": peak,
        "bound_s": bound,
        "ratio": median / bound,
    }


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.policy_step")
    parser.add_argument("--backends", nargs="+", default=["jax", "torch"])
    parser.add_argument("--batches", nargs="+", type=int, default=[256, 32])
    parser.add_argument("--gradients", nargs="+", default=["backprop", "adjoint"])
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--shards", nargs="+", type=int, default=[1, 2], help="jax rows")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    torch.set_num_threads(1)
    start_jax_with_cpu_devices(max(args.shards))
    machine = provenance()
    rows = [
        run_case(backend, shards, batch, gradient, args.steps)
        for backend in args.backends
        for shards in (args.shards if backend == "jax" else [1])
        for batch in args.batches
        for gradient in args.gradients
    ]
    notes = (
        f"- command: `python -m benchmarks.policy_step {shlex.join(arguments)}`\n"
        "- oes, torsional swing-up, exact plant, float32, rk4 dt 0.02 s over 3 s, eta 1e-2, "
        f"regularizer on, Adam; median of {args.steps} steps after the first (compiling) one; "
        "torch on 1 thread; jax rows with shards 2 split each step's batch over 2 CPU devices. "
        "gflop: XLA's count of the jitted loss-and-gradient step (direct "
        "backprop), every rk4 step counted (XLA counts a loop body once: counted unrolled at 1 "
        "and 2 steps, extrapolated); bound_s = gflop / peak_gflops (the machine's best float32 "
        "matmul rate in this run, either library); ratio = step / bound; gbytes: XLA's bytes "
        "accessed by the step's operations (GB)."
    )
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, "Policy step", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
