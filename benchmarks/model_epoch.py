"""One model-training epoch at the seed's sizes, against the FLOP bound measured in the run.

NeuralPH with the seed's widths (M^-1 300-300-300, V 50-50, g 400-400; tanh) on the
torsional pendulum; data: 512 trajectories of 15 rk4 steps (16 samples, dt 0.01 s) under
constant inputs drawn from U(-2, 2), collected on the true plant. One epoch = every
minibatch of ``--batches`` examples once (default 256, the training default;
``phbench.models.training``: derivative loss, 8,192 samples, 32 steps; rollout loss, windows
of 5 rk4 steps, 5,632 windows, 22 steps), one Adam step each. Per backend, shards (JAX),
dtype, loss and batch: the median epoch time over ``--epochs`` epochs after a compiling
step, and

- ``flops``: XLA's count of one jitted loss-and-gradient step (``benchmarks.roofline.
  xla_flops``; forward, the autodiff of H inside the loss and the backward pass) times the
  steps of an epoch: the same math on both backends;
- ``bound_s``: flops / the machine's best matmul rate for the dtype measured in the same
  run (``benchmarks.roofline.machine_peak``: either library, every core, the best shape up
  to 7,680 rows), and ``ratio`` =
  epoch time / bound (1 = at the roofline). A minibatch of 256 rows cannot reach that rate:
  the roofline's own 256-row matmuls run at about half of it.

Usage::

    python -m benchmarks.model_epoch [--backends jax torch] [--dtypes float32 float64]
        [--losses derivative rollout] [--batches 256] [--epochs 3] [--trajectories 512]
        [--shards 1 2] [--torch-threads 1] [--out benchmarks/results]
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
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

from benchmarks.common import (
    provenance,
    start_jax_with_cpu_devices,
    write_results,
)
from benchmarks.roofline import machine_peak, xla_flops
from phbench import PortHamiltonian, default_registry
from phbench.models.data import collect
from phbench.models.training import TrainSettings, examples, minibatches, per_example_loss
from phbench.simulate import sample_initial_states

BENCHMARK = "model-epoch"
COLUMNS = (
    "backend",
    "shards",
    "torch_threads",
    "dtype",
    "loss",
    "batch",
    "steps",
    "epoch_median_s",
    "epoch_min_s",
    "epoch_max_s",
    "gflop",
    "peak_gflops",
    "bound_s",
    "ratio",
)


@cache
def dataset(trajectories: int) -> Any:
    """(system, data): trajectories x 16 samples of the true torsional plant under constant
    inputs; collected once per process (every case trains on the same data)."""
    registry = default_registry()
    system = registry.system("torsional")
    plant = PortHamiltonian(system, registry.backend("torch", dtype="float64"))
    z0 = sample_initial_states(plant, system.task("swingup"), trajectories, seed=0)
    inputs = np.random.default_rng(1).uniform(-2, 2, (trajectories, 1))
    u = plant.backend.asarray(inputs)
    return system, collect(plant, lambda t, z: u, z0, horizon=0.15, dt=0.01)


def batch_loss_of(model: NeuralPH, backend: Any, settings: TrainSettings, data: Any) -> Any:
    """The mean training loss of a minibatch, ``loss(params, *arrays)``, on ``backend``."""
    per_example = per_example_loss(model, backend, settings, data.dt, data.observation)

    def batch_loss(params: Any, *arrays: Any) -> Any:
        return backend.xp.mean(per_example(params, *arrays))

    return batch_loss


def run_case(
    backend_name: str,
    shards: int,
    threads: int,
    dtype: str,
    loss: str,
    batch: int,
    epochs: int,
    trajectories: int,
) -> dict[str, Any]:
    registry = default_registry()
    options = {"shards": shards} if backend_name == "jax" else {}
    backend = registry.backend(backend_name, dtype=dtype, **options)
    torch.set_num_threads(threads)
    system, data = dataset(trajectories)
    settings = TrainSettings(loss=loss, batch_size=batch)
    model = NeuralPH(system, NeuralPHSettings(), init_params(system, NeuralPHSettings(), 0))
    train = examples(data, settings)
    batch_loss = batch_loss_of(model, backend, settings, data)
    size = train[0].shape[0]
    steps = size // batch
    optimizer = backend.optimizer(
        batch_loss, backend.parameters(model.params), settings.optimizer_settings(steps * epochs)
    )
    rng = np.random.default_rng(0)
    first = next(minibatches(size, batch, rng))
    optimizer.step(*(backend.asarray(a[first]) for a in train))  # compile / warm up

    def epoch() -> None:
        for index in minibatches(size, batch, rng):
            optimizer.step(*(backend.asarray(a[index]) for a in train))

    seconds = []
    for _ in range(epochs):
        start = time.perf_counter()
        epoch()
        seconds.append(time.perf_counter() - start)
    flops = epoch_flops(dtype, loss, batch, trajectories)
    peak = machine_peak(dtype)
    median = float(np.median(seconds))
    bound = flops / (peak * 1e9)
    return {
        "backend": backend_name,
        "shards": shards,
        "torch_threads": threads if backend_name == "torch" else "",
        "dtype": dtype,
        "loss": loss,
        "batch": batch,
        "steps": steps,
        "epoch_median_s": median,
        "epoch_min_s": min(seconds),
        "epoch_max_s": max(seconds),
        "gflop": flops / 1e9,
        "peak_gflops": peak,
        "bound_s": bound,
        "ratio": median / bound,
    }


def gradient_step(
    dtype: str, loss: str, batch: int, trajectories: int
) -> tuple[Callable[..., Any], tuple[Any, ...], int]:
    """(value_and_grad of the mean minibatch loss on jax in ``dtype``, its arguments: the
    initial parameters and the first minibatch, the optimizer steps of an epoch): the program
    that the FLOP count and ``benchmarks.kernel_profile`` look at."""
    import jax

    system, data = dataset(trajectories)
    settings = TrainSettings(loss=loss, batch_size=batch)
    backend = default_registry().backend("jax", dtype=dtype)
    model = NeuralPH(system, NeuralPHSettings(), init_params(system, NeuralPHSettings(), 0))
    train = examples(data, settings)
    index = next(minibatches(train[0].shape[0], batch, np.random.default_rng(0)))
    arguments = (backend.parameters(model.params), *(backend.asarray(a[index]) for a in train))
    step = jax.value_and_grad(batch_loss_of(model, backend, settings, data))
    return step, arguments, train[0].shape[0] // batch


@cache
def epoch_flops(dtype: str, loss: str, batch: int, trajectories: int) -> float:
    """XLA's FLOPs of one epoch: one jitted loss-and-gradient step on a minibatch (jax,
    ``dtype``) times the steps of an epoch; the same math for every backend, so counted once
    per (dtype, loss, batch, trajectories)."""
    step, arguments, steps = gradient_step(dtype, loss, batch, trajectories)
    return xla_flops(step, *arguments) * steps


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.model_epoch")
    parser.add_argument("--backends", nargs="+", default=["jax", "torch"])
    parser.add_argument("--dtypes", nargs="+", default=["float32", "float64"])
    parser.add_argument("--losses", nargs="+", default=["derivative", "rollout"])
    parser.add_argument("--batches", nargs="+", type=int, default=[256])
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--trajectories", type=int, default=512)
    parser.add_argument("--shards", nargs="+", type=int, default=[1, 2], help="jax rows")
    parser.add_argument("--torch-threads", nargs="+", type=int, default=[1], help="torch rows")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    start_jax_with_cpu_devices(max(args.shards))
    machine = provenance()
    rows = [
        run_case(backend, shards, threads, dtype, loss, batch, args.epochs, args.trajectories)
        for backend in args.backends
        for shards in (args.shards if backend == "jax" else [1])
        for threads in (args.torch_threads if backend == "torch" else [1])
        for dtype in args.dtypes
        for loss in args.losses
        for batch in args.batches
    ]
    notes = (
        f"- command: `python -m benchmarks.model_epoch {shlex.join(arguments)}`\n"
        "- NeuralPH at the seed's widths on the torsional plant, "
        f"{args.trajectories} trajectories x 15 rk4 "
        f"steps, minibatches of `batch` examples, Adam; median of {args.epochs} epochs after "
        "a compiling step; "
        "torch rows on `torch_threads` intra-op threads; jax rows with shards 2 split each "
        "step's batch over 2 CPU devices. "
        "gflop: XLA's count of the jitted loss-and-gradient step x steps; "
        "bound_s = gflop / peak_gflops (the machine's best matmul rate for the dtype in this "
        "run, either library); ratio = epoch time / bound."
    )
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, "Model epoch", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
