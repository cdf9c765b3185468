"""One model-training epoch at the seed's sizes, against the FLOP bound measured in the run.

NeuralPH at the seed's widths (M^-1 300-300-300, V 50-50, g 400-400; tanh) trained on
``--trajectories`` trajectories of 15 rk4 steps (16 samples, dt 0.01 s) of the true
torsional plant under constant inputs u ~ U(-2, 2); an epoch is every minibatch of
``batch`` examples once, one Adam step each (``phbench.models.training``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

import numpy as np
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

from benchmarks.harness import (
    SHARDS_NOTE,
    Timing,
    benchmark_parser,
    library_cases,
    make_backend,
    start,
    start_jax_with_cpu_devices,
    time_call,
    use_torch_threads,
)
from benchmarks.roofline import BOUND_NOTE, bound_columns, xla_costs
from phbench import PortHamiltonian, default_registry
from phbench.models.data import collect
from phbench.models.training import TrainSettings, examples, minibatches, per_example_loss
from phbench.simulate import sample_initial_states

BENCHMARK = "model-epoch"


@cache
def dataset(trajectories: int) -> Any:
    """(system, data): trajectories x 16 samples of the true torsional plant under constant
    inputs; collected once per process (every case trains on the same data)."""
    registry = default_registry()
    system = registry.system("torsional")
    plant = PortHamiltonian(system, registry.backend("torch", dtype="float64"))
    z0 = sample_initial_states(plant, system.task("swingup"), trajectories, seed=0)
    u = plant.backend.asarray(np.random.default_rng(1).uniform(-2, 2, (trajectories, 1)))
    return system, collect(plant, lambda t, z: u, z0, horizon=0.15, dt=0.01)


def training(
    backend: Any, loss: str, batch: int, trajectories: int
) -> tuple[Callable[..., Any], Any, TrainSettings, tuple[np.ndarray, ...]]:
    """(mean minibatch loss ``loss(params, *arrays)`` on ``backend``, the initial parameters
    on it, the settings, the training arrays (examples x ...)) of a case."""
    system, data = dataset(trajectories)
    settings = TrainSettings(loss=loss, batch_size=batch)
    model = NeuralPH(system, NeuralPHSettings(), init_params(system, NeuralPHSettings(), 0))
    per_example = per_example_loss(model, backend, settings, data.dt, data.observation)

    def batch_loss(params: Any, *arrays: Any) -> Any:
        return backend.xp.mean(per_example(params, *arrays))

    return batch_loss, backend.parameters(model.params), settings, examples(data, settings)


def run_case(
    backend_name: str, shards: int, threads: int | str, dtype: str, loss: str, batch: int,
    epochs: int, trajectories: int,
) -> dict[str, Any]:  # fmt: skip
    """One row: ``epochs`` timed epochs after a compiling step, against the bound."""
    backend = make_backend(backend_name, dtype, shards)
    use_torch_threads(threads)
    batch_loss, params, settings, train = training(backend, loss, batch, trajectories)
    size = train[0].shape[0]
    steps = size // batch
    optimizer = backend.optimizer(batch_loss, params, settings.optimizer_settings(steps * epochs))
    rng = np.random.default_rng(0)

    def step(index: np.ndarray) -> None:
        optimizer.step(*(backend.asarray(a[index]) for a in train))

    def epoch() -> None:
        for index in minibatches(size, batch, rng):
            step(index)

    step(next(minibatches(size, batch, rng)))  # compile / warm up
    timing = Timing.of([time_call(epoch) for _ in range(epochs)])
    row = {
        "backend": backend_name, "shards": shards, "torch_threads": threads, "dtype": dtype,
        "loss": loss, "batch": batch, "steps": steps, "epoch_median_s": timing.median,
        "epoch_min_s": timing.minimum, "epoch_max_s": timing.maximum,
    }  # fmt: skip
    flops = epoch_flops(dtype, loss, batch, trajectories)
    return row | bound_columns({"flops": flops}, dtype, timing.median)


def gradient_step(
    dtype: str, loss: str, batch: int, trajectories: int
) -> tuple[Callable[..., Any], tuple[Any, ...], int]:
    """(value_and_grad of the mean minibatch loss on jax in ``dtype``, its arguments: the
    initial parameters and the first minibatch, the optimizer steps of an epoch): the program
    that the FLOP count and ``benchmarks.diagnostics.kernel_profile`` look at."""
    import jax

    backend = make_backend("jax", dtype)
    batch_loss, params, _, train = training(backend, loss, batch, trajectories)
    index = next(minibatches(train[0].shape[0], batch, np.random.default_rng(0)))
    arguments = (params, *(backend.asarray(a[index]) for a in train))
    return jax.value_and_grad(batch_loss), arguments, train[0].shape[0] // batch


@cache
def epoch_flops(dtype: str, loss: str, batch: int, trajectories: int) -> float:
    """XLA's FLOPs of one epoch: one loss-and-gradient step (jax, ``dtype``) times the steps
    of an epoch; the same for every backend, so counted once per case shape."""
    step, arguments, steps = gradient_step(dtype, loss, batch, trajectories)
    return xla_costs(step, *arguments)["flops"] * steps


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.model_epoch", threads=[1])
    parser.add_argument("--backends", nargs="+", default=["jax", "torch"])
    parser.add_argument("--dtypes", nargs="+", default=["float32", "float64"])
    parser.add_argument("--losses", nargs="+", default=["derivative", "rollout"])
    parser.add_argument("--batches", nargs="+", type=int, default=[256])
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--trajectories", type=int, default=512)
    parser.add_argument("--shards", nargs="+", type=int, default=[1, 2], help="jax rows")
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    args = run.args
    start_jax_with_cpu_devices(max(args.shards))
    rows = [
        run_case(backend, shards, threads, dtype, loss, batch, args.epochs, args.trajectories)
        for backend in args.backends
        for shards, threads in library_cases(backend, args.shards, args.threads)
        for dtype in args.dtypes
        for loss in args.losses
        for batch in args.batches
    ]
    run.write(
        BENCHMARK, "Model epoch", rows, list(rows[0]),
        f"NeuralPH at the seed's widths on the torsional plant, {args.trajectories} "
        "trajectories x 15 rk4 steps, minibatches of `batch` examples, Adam; median of "
        f"{args.epochs} epochs after a compiling step; torch rows on `torch_threads` intra-op "
        f"threads; {SHARDS_NOTE}",
        f"gflop: XLA's count of the jitted loss-and-gradient step x steps; {BOUND_NOTE}",
    )  # fmt: skip


if __name__ == "__main__":
    main()
