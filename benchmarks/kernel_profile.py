"""Where a compiled step's time goes: XLA's CPU kernels of one loss-and-gradient step.

The program profiled is ``jax.jit(jax.value_and_grad(loss))`` of a benchmark's problem at
the batch one device runs (``--batch`` / ``--shards``: with 2 shards each CPU device runs
this program on its half), float32, adjoint or backprop:

- ``peer``: the peer problem of ``benchmarks.peer_problem`` (batch 2048 over 2 shards);
- ``policy``: the ``oes`` policy step of ``benchmarks.policy_step`` (batch 256 over 2)
  over ``--horizon`` s (default 3, the benchmark's);
- ``model``: a derivative-loss minibatch of ``benchmarks.model_epoch`` (NeuralPH at the
  seed's widths; batch 1024, one shard, plain backprop: no solver inside this loss);
- ``run``: the policy step of a co-learning run of ``--config`` (the run ``--where``
  selects, as in ``benchmarks.policy_floor``: its controller, cost and rk4 step on its
  learned design model; default batch: the run's, one shard) over ``--horizon`` s.

After two untimed calls (compilation, warm-up), ``--steps`` calls run under
``jax.profiler.trace``; the trace is read back with ``jax.profiler.ProfileData`` and the
time that XLA's worker threads spent in each kernel is summed per kind (the kernel's HLO
name without its ``.N`` suffix: ``ynn_fusion`` a matmul run by the YNNPACK library, ``dot``
one by XLA's own emitter, ``..._fusion`` a fused element-wise loop named after its first
operations) and output shape (from the compiled HLO). Columns: ``per_step`` (kernels of
that kind and shape per step), ``us_each``, ``ms_per_step``, ``share`` (of all kernel time).
The notes give the wall time per step, the kernel time per step (summed over threads:
kernel / wall is the average number of busy cores) and the kernel count per step. Rows
below ``--min-share`` are summed into one ``(rest)`` row. The notes also give the trace's
coverage, the time from its first kernel to its last over the profiled steps' wall time:
below 90 % the profiler dropped events, and the notes say so (profile fewer steps or a
shorter horizon).

Usage::

    python -m benchmarks.kernel_profile [--problem peer] [--batch 2048] [--shards 2]
        [--gradient adjoint] [--steps 2] [--horizon 3] [--out benchmarks/results]
    python -m benchmarks.kernel_profile --problem run --horizon 0.4 --gradient backprop \
        --config configs/paper/two_link-paradigms.yaml \
        --where controller=oes paradigm=learned seed=0
"""

from __future__ import annotations

import argparse
import re
import shlex
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from benchmarks.common import provenance, write_results
from benchmarks.run_profile import select

BENCHMARK = "kernel-profile"
PROBLEMS = ("peer", "policy", "model", "run")
DEFAULT_BATCH = {"peer": 2048, "policy": 256, "model": 1024}
COLUMNS = (
    "problem",
    "gradient",
    "batch",
    "kind",
    "shape",
    "per_step",
    "us_each",
    "ms_per_step",
    "share",
)
#: Trace events that are not kernels: the runtime's own spans (``ThunkExecutor::Execute``,
#: ``ThreadpoolListener::Record``, ...: every name with ``::``), loop containers, end marks.
NOT_KERNELS = re.compile(r"^(end: |while|conditional|call)|::")
INSTRUCTION = re.compile(r"^\s*(?:ROOT )?%([\w.\-]+) = ([a-z0-9]+\[[\d,]*\])", re.MULTILINE)


def problem_step(
    problem: str, batch: int, adjoint: bool, horizon: float, run_step: Any = None
) -> tuple[Callable[..., Any], tuple[Any, ...]]:
    """(loss_and_grad, its arguments) of ``problem`` at ``batch`` on the jax backend, as the
    benchmark's own FLOP count builds it (``horizon``: the policy and run problems', in s;
    ``run_step``: the ``run`` problem's ``benchmarks.policy_floor.PolicyStep``)."""
    if problem == "run":
        import jax

        policy = run_step.with_batch(batch)
        settings = replace(policy.settings, horizon=horizon, adjoint=adjoint)
        loss, params, objective = policy.loss_and_state(settings)
        return jax.value_and_grad(loss), (params, objective.initial_states(0))
    if problem == "peer":
        from benchmarks.peer_problem import gradient_step

        step, arguments, _ = gradient_step(batch, adjoint)
    elif problem == "policy":
        from benchmarks.policy_step import gradient_step

        step, arguments, _ = gradient_step(batch, adjoint, horizon)
    else:
        from benchmarks.model_epoch import gradient_step

        step, arguments, _ = gradient_step("float32", "derivative", batch, 512)
    return step, arguments


def output_shapes(hlo: str) -> dict[str, str]:
    """HLO instruction name -> its output shape, e.g. ``dot.12`` -> ``f32[1024,64]``."""
    return dict(INSTRUCTION.findall(hlo))


def kernel_times(trace_folder: Path) -> tuple[Counter, Counter, float]:
    """(nanoseconds, count) per kernel name over every XLA worker thread of the trace, and
    the seconds from the first kernel's start to the last one's end."""
    import jax

    [trace] = trace_folder.rglob("*.xplane.pb")
    profile = jax.profiler.ProfileData.from_file(str(trace))
    nanoseconds: Counter = Counter()
    counts: Counter = Counter()
    first, last = float("inf"), float("-inf")
    for plane in profile.planes:
        for line in plane.lines:
            if not line.name.startswith("tf_XLA"):
                continue
            for event in line.events:
                if not NOT_KERNELS.search(event.name):
                    nanoseconds[event.name] += event.duration_ns
                    counts[event.name] += 1
                    first, last = min(first, event.start_ns), max(last, event.end_ns)
    return nanoseconds, counts, max(last - first, 0.0) / 1e9


def profile(args: argparse.Namespace) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """The table's rows and the per-step totals (wall, kernel time, kernel count)."""
    import jax

    per_device = args.batch // args.shards
    step, arguments = problem_step(
        args.problem, per_device, args.gradient == "adjoint", args.horizon, args.run_step
    )
    compiled = jax.jit(step)
    for _ in range(2):
        jax.block_until_ready(compiled(*arguments))
    shapes = output_shapes(compiled.lower(*arguments).compile().as_text())
    with tempfile.TemporaryDirectory() as folder:
        with jax.profiler.trace(folder):
            start = time.perf_counter()
            for _ in range(args.steps):
                jax.block_until_ready(compiled(*arguments))
            wall = (time.perf_counter() - start) / args.steps
        nanoseconds, counts, span = kernel_times(Path(folder))
    grouped: Counter = Counter()
    grouped_counts: Counter = Counter()
    for name, total in nanoseconds.items():
        key = (re.sub(r"\.\d+$", "", name), shapes.get(name, ""))
        grouped[key] += total
        grouped_counts[key] += counts[name]
    kernel_total = sum(grouped.values())
    rows: list[dict[str, Any]] = []
    rest = [0, 0]
    for (kind, shape), total in grouped.most_common():
        share = total / kernel_total
        if share < args.min_share:
            rest[0] += total
            rest[1] += grouped_counts[(kind, shape)]
            continue
        rows.append(row(args, per_device, kind, shape, total, grouped_counts[(kind, shape)], share))
    if rest[1]:
        rows.append(row(args, per_device, "(rest)", "", rest[0], rest[1], rest[0] / kernel_total))
    totals = {
        "wall_s": wall,
        "kernel_s": kernel_total / 1e9 / args.steps,
        "kernels": sum(grouped_counts.values()) / args.steps,
        "coverage": span / (wall * args.steps),
    }
    return rows, totals


def row(
    args: argparse.Namespace,
    batch: int,
    kind: str,
    shape: str,
    nanoseconds: float,
    count: int,
    share: float,
) -> dict[str, Any]:
    return {
        "problem": args.problem,
        "gradient": args.gradient,
        "batch": batch,
        "kind": kind,
        "shape": shape,
        "per_step": count / args.steps,
        "us_each": nanoseconds / count / 1e3,
        "ms_per_step": nanoseconds / args.steps / 1e6,
        "share": share,
    }


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.kernel_profile")
    parser.add_argument("--problem", choices=PROBLEMS, default="peer")
    parser.add_argument("--batch", type=int, default=None, help="peer 2048, policy 256, model 1024")
    parser.add_argument("--shards", type=int, default=2)
    parser.add_argument("--gradient", choices=("adjoint", "backprop"), default="adjoint")
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--horizon", type=float, default=3.0, help="policy problem (s)")
    parser.add_argument("--min-share", type=float, default=0.01)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--config", type=Path, help="run problem: the sweep config")
    parser.add_argument("--where", nargs="*", default=[], metavar="COLUMN=VALUE")
    args = parser.parse_args(argv)
    args.run = args.run_step = None
    if args.problem == "run":
        if args.config is None:
            parser.error("--problem run needs --config")
        from benchmarks.policy_floor import PolicyStep

        args.run = select(args.config, dict(item.split("=", 1) for item in args.where))
        args.run_step = PolicyStep(args.run.spec)
        args.shards = 1
        if args.batch is None:
            args.batch = args.run_step.settings.batch
    if args.batch is None:
        args.batch = DEFAULT_BATCH[args.problem]
    if args.problem == "model":  # no solver inside the loss: plain backprop, one device
        args.shards, args.gradient = 1, "backprop"
    if args.shards < 1 or args.batch < args.shards:
        parser.error(f"--batch {args.batch} cannot be split over --shards {args.shards}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    rows, totals = profile(args)
    horizon = f", horizon {args.horizon:g} s" if args.problem in ("policy", "run") else ""
    coverage = totals["coverage"]
    run = f" (run {args.run.run_id} of `{args.config}`)" if args.run else ""
    truncated = (
        f"\n- **the trace is truncated**: its kernels span {coverage:.0%} of the profiled "
        "time (the profiler dropped events); profile fewer steps or a shorter horizon"
        if coverage < 0.9
        else ""
    )
    notes = (
        f"- command: `python -m benchmarks.kernel_profile {shlex.join(arguments)}`\n"
        f"- the {args.problem} problem's{run} jitted loss-and-gradient ({args.gradient}, float32"
        f"{horizon}) "
        f"at batch {args.batch // args.shards}, the part one of {args.shards} shard(s) runs; "
        f"{args.steps} profiled steps; the columns are described in "
        "`benchmarks/kernel_profile.py`\n"
        f"- per step: wall {totals['wall_s']:.4g} s, kernel time {totals['kernel_s']:.4g} s "
        f"over XLA's threads ({totals['kernel_s'] / totals['wall_s']:.2f} cores busy on "
        f"average), {totals['kernels']:.0f} kernels; the trace's kernels span "
        f"{coverage:.0%} of the profiled time{truncated}"
    )
    name = f"{BENCHMARK}-{args.problem}"
    print(write_results(args.out, name, provenance(), rows, COLUMNS, "Kernel profile", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
