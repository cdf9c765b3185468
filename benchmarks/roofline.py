"""Roofline of this machine at the networks' matmul shapes, and XLA's FLOP counts.

Achieved GFLOP/s of one dense matmul, 2 B k n floating-point operations, per library
(torch, jax), dtype (float32, float64), shape and product, measured in the run (median over
repeats; jax timed after compilation, blocking on the result; torch on the threads it is
given). The shapes are the hidden layers of the seed's networks (M^-1 300-300-300, g
400-400, V 50-50, the controllers' 64-64) at the batches the benchmarks use; the products
are the three that training a layer y = x W computes (``PRODUCTS``):

- ``forward``: y = x W, (B, k) @ (k, n) (also every forward tangent v W);
- ``input-gradient``: dx = dy W^T, (B, n) @ (k, n)^T;
- ``weight-gradient``: dW = x^T dy, (B, k)^T @ (B, n), a contraction over the batch.

Each library gets the transposes as autodiff gives them (a transposed view in torch, the
dot's dimension numbers in XLA), so a slow product shows up here as it does in a training
step. ``peak_rate`` and ``machine_peak``, the rate every FLOP bound divides by, take the
fastest forward product: the bound stays the most optimistic one.

``xla_flops(fn, *args)`` is the operation count XLA's cost analysis gives for a jitted
function (forward, autodiff and backward included when ``fn`` computes them): with the best
achieved rate it gives a time bound, count / rate, for any benchmark. XLA counts the body of
a loop once, whatever its trip count (tested), so a function that integrates N solver steps
in a loop is counted with ``unrolled_odeint`` (the same rk4 steps as a Python loop, which
XLA sees step by step) at 1 and 2 steps, and ``steps_costs`` extrapolates to N: every step
costs the same. ``xla_costs`` adds XLA's counts of transcendental functions and of bytes
accessed, which show where a step far from its FLOP bound spends its time.

Usage::

    python -m benchmarks.roofline [--batches 256 1024 7680] [--repeats 20] [--threads 1 2]
        [--products forward input-gradient weight-gradient] [--out benchmarks/results]

writes ``<out>/roofline-<YYYY-MM-DD>-<host>.csv`` and a ``.md`` beside it.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import itertools
import os
import shlex
import sys
from collections.abc import Callable, Iterator, Sequence
from functools import cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from benchmarks.common import (
    provenance,
    time_repeats,
    write_results,
)
from phbench.backend import RK4_TABLEAU

BENCHMARK = "roofline"
#: (k, n) of the hidden layers benchmarked: the seed's M^-1, g, V and controller widths.
LAYERS: tuple[tuple[int, int], ...] = ((300, 300), (400, 400), (50, 50), (64, 64))


class Product(NamedTuple):
    """One of a layer's training products for batch B and a (k, n) layer: its operands'
    shapes and how it multiplies them (any array library with ``@`` and ``.T``); each is
    2 B k n FLOPs."""

    left_shape: Callable[[int, int, int], tuple[int, int]]
    right_shape: Callable[[int, int, int], tuple[int, int]]
    apply: Callable[[Any, Any], Any]


PRODUCTS: dict[str, Product] = {
    "forward": Product(lambda b, k, n: (b, k), lambda b, k, n: (k, n), lambda x, w: x @ w),
    "input-gradient": Product(
        lambda b, k, n: (b, n), lambda b, k, n: (k, n), lambda dy, w: dy @ w.T
    ),
    "weight-gradient": Product(
        lambda b, k, n: (b, k), lambda b, k, n: (b, n), lambda x, dy: x.T @ dy
    ),
}
COLUMNS = (
    "library",
    "torch_threads",
    "dtype",
    "product",
    "batch",
    "k",
    "n",
    "repeats",
    "median_s",
    "min_s",
    "gflops",
)


def multiply(product: str, left: Any, right: Any) -> Any:
    """``product`` (``PRODUCTS``) of the two operands."""
    return PRODUCTS[product].apply(left, right)


def matmul_call(
    library: str, dtype: str, batch: int, k: int, n: int, product: str = "forward"
) -> Callable[[], object]:
    """A call that computes one ``product`` (``PRODUCTS``) of a (k, n) layer at ``batch``
    and waits for it."""
    rng = np.random.default_rng(0)
    left_shape = PRODUCTS[product].left_shape(batch, k, n)
    right_shape = PRODUCTS[product].right_shape(batch, k, n)
    a = rng.standard_normal(left_shape).astype(dtype)
    b = rng.standard_normal(right_shape).astype(dtype)
    if library == "torch":
        import torch

        left, right = torch.from_numpy(a), torch.from_numpy(b)
        return lambda: multiply(product, left, right)
    import jax

    jax.config.update("jax_enable_x64", True)
    left, right = jax.numpy.asarray(a), jax.numpy.asarray(b)
    compiled = jax.jit(lambda x, y: multiply(product, x, y))
    compiled(left, right).block_until_ready()  # compile outside the timing
    return lambda: compiled(left, right).block_until_ready()


#: The quantities of XLA's cost analysis that the benchmarks record.
COSTS = ("flops", "transcendentals", "bytes accessed")


def xla_costs(fn: Callable[..., Any], *args: Any) -> dict[str, float]:
    """XLA's cost analysis of ``jax.jit(fn)(*args)``: floating-point operations,
    transcendental functions evaluated, and bytes read and written by its operations (after
    fusion: the operands of every fused kernel, an upper bound on memory traffic)."""
    import jax

    analysis = jax.jit(fn).lower(*args).compile().cost_analysis()
    if isinstance(analysis, list):  # older jax: one dict per computation
        analysis = analysis[0]
    return {key: float(analysis.get(key, 0.0)) for key in COSTS}


def xla_flops(fn: Callable[..., Any], *args: Any) -> float:
    """Floating-point operations of ``jax.jit(fn)(*args)`` by XLA's cost analysis."""
    return xla_costs(fn, *args)["flops"]


@contextlib.contextmanager
def unrolled_odeint(backend: Any) -> Iterator[None]:
    """Within the block, ``backend.odeint`` (fixed-step ``rk4`` only) is a Python loop of
    the rk4 steps of ``phbench.backend.RK4_TABLEAU`` on the grid, the same arithmetic as
    the solver's, so that XLA's cost analysis sees every step."""
    c, a, b = RK4_TABLEAU["c"], RK4_TABLEAU["a"], RK4_TABLEAU["b"]
    xp = backend.xp

    def odeint(f: Any, z0: Any, ts: Any, *, args: Any = None, method: str = "rk4", **_: Any):
        if method != "rk4":
            raise ValueError("unrolled_odeint counts fixed-step rk4 only")
        states = [z0]
        for t0, t1 in itertools.pairwise(np.asarray(ts, dtype=float)):
            dt = t1 - t0
            stages: list[Any] = []
            for i, ci in enumerate(c):
                increment = sum(a[i - 1][j] * stages[j] for j in range(i)) if i else 0.0
                stages.append(f(t0 + ci * dt, states[-1] + dt * increment, args))
            states.append(states[-1] + dt * sum(bi * k for bi, k in zip(b, stages, strict=True)))
        return xp.stack(states)

    backend.odeint = odeint
    try:
        yield
    finally:
        del backend.odeint  # the class's method again


@cache
def peak_rate(library: str, dtype: str) -> float:
    """The best achieved GFLOP/s of the roofline's forward matmuls for this library and
    dtype: the fastest of 10 calls per shape, the best shape; measured once per process, torch on
    every core (its thread setting is restored after)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(os.cpu_count() or 1)
    try:
        rates = []
        for batch in (256, 7680):
            for k, n in LAYERS:
                call = matmul_call(library, dtype, batch, k, n)
                timing = time_repeats(call, 10, budget_s=1.0)
                rates.append(2 * batch * k * n / timing.minimum / 1e9)
    finally:
        torch.set_num_threads(threads)
    return max(rates)


def machine_peak(dtype: str) -> float:
    """The machine's matmul bound for ``dtype``: the best ``peak_rate`` of the libraries
    installed (GFLOP/s), the rate every benchmark's FLOP bound divides by."""
    return max(peak_rate(library, dtype) for library in available_libraries())


def steps_costs(count: Callable[[int], dict[str, float]], steps: int) -> dict[str, float]:
    """Costs at ``steps`` solver steps from those at 1 and 2 (``count(k)``, e.g. ``xla_costs``
    under ``unrolled_odeint``): count(1) + (steps - 1) (count(2) - count(1)) per quantity,
    every step costing the same."""
    one, two = count(1), count(2)
    return {key: one[key] + (steps - 1) * (two[key] - one[key]) for key in one}


def measure(args: argparse.Namespace) -> list[dict[str, Any]]:
    """One row per library, torch thread count (jax: XLA's own threading), dtype, product and
    shape."""
    import torch

    rows = []
    for library in args.libraries:
        for threads in args.threads if library == "torch" else [""]:
            if threads:
                torch.set_num_threads(threads)
            cases = itertools.product(("float32", "float64"), args.products, args.batches, LAYERS)
            for dtype, product, batch, (k, n) in cases:
                call = matmul_call(library, dtype, batch, k, n, product)
                timing = time_repeats(call, args.repeats, budget_s=2.0)
                rows.append(
                    {
                        "library": library,
                        "torch_threads": threads,
                        "dtype": dtype,
                        "product": product,
                        "batch": batch,
                        "k": k,
                        "n": n,
                        "repeats": timing.repeats,
                        "median_s": timing.median,
                        "min_s": timing.minimum,
                        "gflops": 2 * batch * k * n / timing.median / 1e9,
                    }
                )
    return rows


def best_rates(rows: Sequence[dict[str, Any]]) -> dict[str, dict[tuple[str, str], float]]:
    """{product: {(library, dtype): best median GFLOP/s}} over the measured rows."""
    best: dict[str, dict[tuple[str, str], float]] = {}
    for row in rows:
        rates = best.setdefault(row["product"], {})
        key = (row["library"], row["dtype"])
        rates[key] = max(rates.get(key, 0.0), row["gflops"])
    return best


def available_libraries() -> list[str]:
    """torch, and jax when installed."""
    return ["torch"] + (["jax"] if importlib.util.find_spec("jax") else [])


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.roofline")
    parser.add_argument("--libraries", nargs="+", default=available_libraries())
    parser.add_argument("--batches", nargs="+", type=int, default=[256, 1024, 7680])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--products", nargs="+", choices=list(PRODUCTS), default=list(PRODUCTS))
    parser.add_argument(
        "--threads", nargs="+", type=int, default=[1, 2], help="torch intra-op threads"
    )
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    machine = provenance()
    rows = measure(args)
    peaks = "; ".join(
        f"{product}: "
        + ", ".join(f"{lib} {dtype} {rate:.1f}" for (lib, dtype), rate in best.items())
        for product, best in best_rates(rows).items()
    )
    bounds = ", ".join(f"{dtype} {machine_peak(dtype):.1f}" for dtype in ("float32", "float64"))
    notes = (
        f"- command: `python -m benchmarks.roofline {shlex.join(arguments)}`\n"
        f"- one matmul of 2 batch k n FLOPs per row (`product`: forward (batch, k) @ (k, n), "
        f"input-gradient (batch, n) @ (k, n)^T, weight-gradient (batch, k)^T @ (batch, n)), "
        f"median of up to {args.repeats} calls within 2 s; torch on `torch_threads` "
        f"thread(s), jax (XLA CPU) with its own threads after compilation.\n"
        f"- best achieved GFLOP/s (medians) per product: {peaks}\n"
        f"- the machine's matmul bound (`machine_peak`: fastest forward call, either library, "
        f"every core), the rate the other benchmarks divide by: {bounds}"
    )
    table = write_results(args.out, BENCHMARK, machine, rows, COLUMNS, "Roofline", notes)
    print(table)
    print(notes)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
