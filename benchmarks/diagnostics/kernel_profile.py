"""Where a compiled step's time goes: XLA's CPU kernels of one loss-and-gradient step.

The program profiled is ``jax.jit(jax.value_and_grad(loss))`` of a problem in float32
(adjoint or backprop), at the batch one of ``--shards`` devices runs (``--batch`` / shards):
``peer`` the step of ``benchmarks.peer_problem``; ``policy`` the ``oes`` step of
``benchmarks.policy_step`` over ``--horizon`` s; ``model`` a derivative-loss minibatch of
``benchmarks.model_epoch`` (one shard, backprop); ``run`` the policy step of the co-learning
run that ``--config CONFIG --where COLUMN=VALUE ...`` selects (``policy_floor.PolicyStep``,
one shard) over ``--horizon`` s (an option here: the other problems take no config).

After two untimed calls, ``--steps`` calls run under ``jax.profiler.trace``; the nanoseconds
XLA's worker threads spent in each kernel are summed per kind (the HLO name without its
``.N`` suffix) and output shape: ``per_step`` (kernels per step), ``us_each``,
``ms_per_step`` and ``share`` (of all kernel time), those below ``--min-share`` summed into
``(rest)``.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from benchmarks import model_epoch, peer_problem, policy_step
from benchmarks.diagnostics.policy_floor import PolicyStep
from benchmarks.harness import benchmark_parser, run_named, selected_run, start

NAME = "kernel-profile"
DEFAULT_BATCH = {"peer": 2048, "policy": 256, "model": 1024}
#: Trace events that are not kernels: the runtime's own spans (``ThunkExecutor::Execute``,
#: ``ThreadpoolListener::Record``, ...: every name with ``::``), loop containers, end marks.
NOT_KERNELS = re.compile(r"^(end: |while|conditional|call)|::")
INSTRUCTION = re.compile(r"^\s*(?:ROOT )?%([\w.\-]+) = ([a-z0-9]+\[[\d,]*\])", re.MULTILINE)


def problem_step(args: argparse.Namespace, batch: int) -> tuple[Callable[..., Any], tuple]:
    """(loss_and_grad, its arguments) of the problem at ``batch`` on the jax backend, as the
    benchmark's own FLOP count builds it."""
    adjoint = args.gradient == "adjoint"
    if args.problem == "peer":
        return peer_problem.gradient_step(batch, adjoint)[:2]
    if args.problem == "policy":
        return policy_step.gradient_step(batch, adjoint, args.horizon)[:2]
    if args.problem == "model":
        return model_epoch.gradient_step("float32", "derivative", batch, 512)[:2]
    policy = args.run_step.with_batch(batch)
    settings = replace(policy.settings, horizon=args.horizon, adjoint=adjoint)
    return policy_step.loss_gradient(*policy.objective_and_loss(settings))[:2]


def kernel_times(trace_folder: Path, shapes: dict[str, str]) -> tuple[Counter, Counter, float]:
    """(nanoseconds, count) per (kind, output shape) over every XLA worker thread of the
    trace (``shapes``: HLO name -> output shape), and the seconds from the first kernel's
    start to the last one's end."""
    import jax

    [trace] = trace_folder.rglob("*.xplane.pb")
    kernels = [
        event
        for plane in jax.profiler.ProfileData.from_file(str(trace)).planes
        for line in plane.lines
        if line.name.startswith("tf_XLA")
        for event in line.events
        if not NOT_KERNELS.search(event.name)
    ]
    keys = [(re.sub(r"\.\d+$", "", event.name), shapes.get(event.name, "")) for event in kernels]
    nanoseconds: Counter = Counter()
    for key, event in zip(keys, kernels, strict=True):
        nanoseconds[key] += event.duration_ns
    counts = Counter(keys)
    first = min((event.start_ns for event in kernels), default=0.0)
    last = max((event.end_ns for event in kernels), default=0.0)
    return nanoseconds, counts, (last - first) / 1e9


def traced(args: argparse.Namespace, batch: int) -> tuple[Counter, Counter, dict[str, float]]:
    """Nanoseconds and count per (kind, shape) over the ``--steps`` profiled steps, and the
    totals: per step the wall and kernel seconds and the kernel count, and the coverage."""
    import jax

    step, arguments = problem_step(args, batch)
    compiled = jax.jit(step)
    for _ in range(2):
        jax.block_until_ready(compiled(*arguments))
    shapes = dict(INSTRUCTION.findall(compiled.lower(*arguments).compile().as_text()))
    with tempfile.TemporaryDirectory() as folder:
        with jax.profiler.trace(folder):
            began = time.perf_counter()
            for _ in range(args.steps):
                jax.block_until_ready(compiled(*arguments))
            wall = (time.perf_counter() - began) / args.steps
        nanoseconds, counts, span = kernel_times(Path(folder), shapes)
    totals = {
        "wall_s": wall,
        "kernel_s": sum(nanoseconds.values()) / 1e9 / args.steps,
        "kernels": sum(counts.values()) / args.steps,
        "coverage": span / (wall * args.steps),
    }
    return nanoseconds, counts, totals


def kind_rows(
    args: argparse.Namespace, batch: int, nanoseconds: Counter, counts: Counter
) -> list[dict[str, Any]]:
    """One row per (kind, shape) of at least ``--min-share`` of the kernel time, by time,
    then ``(rest)``: the others summed."""
    total = sum(nanoseconds.values())
    kept = [key for key, spent in nanoseconds.most_common() if spent >= args.min_share * total]
    rest = [key for key in nanoseconds if key not in kept]
    entries = [(*key, nanoseconds[key], counts[key]) for key in kept]
    if rest:
        spent, count = (sum(table[key] for key in rest) for table in (nanoseconds, counts))
        entries.append(("(rest)", "", spent, count))
    return [
        {
            "problem": args.problem,
            "gradient": args.gradient,
            "batch": batch,
            "kind": kind,
            "shape": shape,
            "per_step": count / args.steps,
            "us_each": spent / count / 1e3,
            "ms_per_step": spent / args.steps / 1e6,
            "share": spent / total,
        }
        for kind, shape, spent, count in entries
    ]


def checked(args: argparse.Namespace) -> argparse.Namespace:
    """The arguments with the problem's defaults filled in (and the ``run`` problem's run);
    a combination that cannot run is a one-line error."""
    args.run = None
    if args.problem == "run":
        if args.config is None:
            raise SystemExit("error: --problem run needs --config CONFIG")
        args.run = selected_run(args.config, args.where)
        args.run_step = PolicyStep(args.run.spec)
        args.shards = 1
        if args.batch is None:
            args.batch = args.run_step.settings.batch
    if args.problem == "model":  # no solver inside the loss: plain backprop, one device
        args.shards, args.gradient = 1, "backprop"
    if args.batch is None:
        args.batch = DEFAULT_BATCH[args.problem]
    if args.batch < args.shards or args.shards < 1:
        raise SystemExit(f"error: --batch {args.batch} cannot be split over --shards {args.shards}")
    return args


def notes(args: argparse.Namespace, totals: dict[str, float], batch: int) -> list[str]:
    """The notes' lines: what was profiled, the per-step totals and the coverage (the first
    kernel to the last over the profiled wall time; below 90 %: dropped events)."""
    horizon = f", horizon {args.horizon:g} s" if args.problem in ("policy", "run") else ""
    run = f" ({run_named(args.config, args.where, args.run)})" if args.run else ""
    coverage = f"the trace's kernels span {totals['coverage']:.0%} of the profiled time"
    if totals["coverage"] < 0.9:
        coverage += ": **the trace is truncated** (the profiler dropped events); profile fewer "
        coverage += "steps or a shorter horizon"
    return [
        f"the {args.problem} problem's{run} jitted loss-and-gradient ({args.gradient}, float32"
        f"{horizon}) at batch {batch}, the part one of {args.shards} shard(s) runs; "
        f"{args.steps} profiled steps; the columns are described in "
        "`benchmarks/diagnostics/kernel_profile.py`",
        f"per step: wall {totals['wall_s']:.4g} s, kernel time {totals['kernel_s']:.4g} s over "
        f"XLA's threads ({totals['kernel_s'] / totals['wall_s']:.2f} cores busy on average), "
        f"{totals['kernels']:.0f} kernels; {coverage}",
    ]


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0])
    parser.add_argument("--problem", choices=(*DEFAULT_BATCH, "run"), default="peer")
    parser.add_argument("--batch", type=int, help="default: peer 2048, policy 256, model 1024")
    parser.add_argument("--shards", type=int, default=2)
    parser.add_argument("--gradient", choices=("adjoint", "backprop"), default="adjoint")
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--horizon", type=float, default=3.0, help="policy and run problems (s)")
    parser.add_argument("--min-share", type=float, default=0.01)
    parser.add_argument("--config", type=Path, help="run problem: the sweep config")
    parser.add_argument("--where", nargs="*", default=[], metavar="COLUMN=VALUE")
    invocation = start(parser, argv)
    args = checked(invocation.args)
    batch = args.batch // args.shards
    nanoseconds, counts, totals = traced(args, batch)
    rows = kind_rows(args, batch, nanoseconds, counts)
    invocation.write(
        f"{NAME}-{args.problem}", "Kernel profile", rows, list(rows[0]), *notes(args, totals, batch)
    )


if __name__ == "__main__":
    main()
