"""Roofline of this machine at the networks' matmul shapes, and XLA's FLOP counts.

Each row: the achieved GFLOP/s, 2 B k n / median seconds, of one of the three training
products (``PRODUCTS``) of a (k, n) hidden layer (``LAYERS``) at batch B, per library, torch
thread count and dtype, each operand transposed as autodiff gives it (a view in torch, the
dot's dimension numbers in XLA). ``machine_peak`` is the rate every FLOP bound divides by
(``bound_columns``); XLA counts a loop body once whatever its trip count, so a step that
integrates N solver steps is counted at 1 and 2 steps under ``unrolled_odeint`` and
extrapolated to N (``unrolled_costs``).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import itertools
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from functools import cache
from typing import Any, NamedTuple

import numpy as np

from benchmarks.harness import (
    benchmark_parser,
    library_cases,
    start,
    time_repeats,
    use_torch_threads,
)
from phbench.backend import RK4_TABLEAU

BENCHMARK = "roofline"
#: (k, n) of the hidden layers benchmarked: the seed's M^-1, g, V and controller widths.
LAYERS: tuple[tuple[int, int], ...] = ((300, 300), (400, 400), (50, 50), (64, 64))
#: XLA's cost analysis quantities, and the record's column for each (in units of 1e9).
COSTS = {"flops": "gflop", "transcendentals": "gtranscendentals", "bytes accessed": "gbytes"}
#: The notes' lines on ``bound_columns``, and on the costs of a step that integrates with rk4.
BOUND_NOTE = (
    "bound_s = gflop / peak_gflops (`machine_peak`: the machine's best matmul rate for the "
    "dtype in this run, either library, every core); ratio = median time / bound_s"
)
UNROLLED_NOTE = (
    "gflop: XLA's count of the jitted loss-and-gradient step (direct backprop), every rk4 step "
    "counted (XLA counts a loop body once: counted unrolled at 1 and 2 steps, extrapolated); "
    "gbytes: XLA's bytes accessed by the step's operations (GB)"
)
#: The programs that ``unrolled_costs`` counts: solver steps -> (function, its arguments,
#: the backend whose ``odeint`` it calls).
Program = Callable[[int], tuple[Callable[..., Any], tuple[Any, ...], Any]]


class Product(NamedTuple):
    """One of a layer's training products, 2 B k n FLOPs for batch B and a (k, n) layer: its
    operands, of ``x`` (B, k), ``w`` (k, n) and ``dy`` (B, n), and how it multiplies them
    (``@`` and ``.T`` of any array library)."""

    left: str
    right: str
    apply: Callable[[Any, Any], Any]

    def shapes(self, batch: int, k: int, n: int) -> tuple[tuple[int, int], tuple[int, int]]:
        """The shapes of its two operands."""
        operands = {"x": (batch, k), "w": (k, n), "dy": (batch, n)}
        return operands[self.left], operands[self.right]


PRODUCTS: dict[str, Product] = {
    # y = x W: (B, k) @ (k, n), also every forward tangent v W
    "forward": Product("x", "w", lambda x, w: x @ w),
    # dx = dy W^T: (B, n) @ (k, n)^T
    "input-gradient": Product("dy", "w", lambda dy, w: dy @ w.T),
    # dW = x^T dy: (B, k)^T @ (B, n), a contraction over the batch
    "weight-gradient": Product("x", "dy", lambda x, dy: x.T @ dy),
}


def matmul_call(
    library: str, dtype: str, batch: int, k: int, n: int, product: str = "forward"
) -> Callable[[], object]:
    """A call that computes one ``product`` of a (k, n) layer at ``batch`` and waits for it
    (jax: compiled before it is returned)."""
    rng = np.random.default_rng(0)
    a, b = (
        rng.standard_normal(shape).astype(dtype) for shape in PRODUCTS[product].shapes(batch, k, n)
    )
    multiply = PRODUCTS[product].apply
    if library == "torch":
        import torch

        left, right = torch.from_numpy(a), torch.from_numpy(b)
        return lambda: multiply(left, right)
    import jax

    jax.config.update("jax_enable_x64", True)
    left, right = jax.numpy.asarray(a), jax.numpy.asarray(b)
    compiled = jax.jit(multiply)
    compiled(left, right).block_until_ready()
    return lambda: compiled(left, right).block_until_ready()


def xla_costs(fn: Callable[..., Any], *args: Any) -> dict[str, float]:
    """XLA's cost analysis of ``jax.jit(fn)(*args)`` (``COSTS``): floating-point operations,
    transcendental functions evaluated, and bytes read and written by its operations (after
    fusion: the operands of every fused kernel, an upper bound on memory traffic)."""
    import jax

    analysis = jax.jit(fn).lower(*args).compile().cost_analysis()
    if isinstance(analysis, list):  # older jax: one dict per computation
        analysis = analysis[0]
    return {key: float(analysis.get(key, 0.0)) for key in COSTS}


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


def steps_costs(count: Callable[[int], dict[str, float]], steps: int) -> dict[str, float]:
    """Costs at ``steps`` solver steps from those at 1 and 2 (``count(k)``, e.g. ``xla_costs``
    under ``unrolled_odeint``): count(1) + (steps - 1) (count(2) - count(1)) per quantity,
    every step costing the same."""
    one, two = count(1), count(2)
    return {key: one[key] + (steps - 1) * (two[key] - one[key]) for key in one}


def unrolled_costs(program: Program, steps: int) -> dict[str, float]:
    """XLA's costs of ``program(steps)`` with every one of its rk4 steps counted: the
    program at 1 and 2 steps under ``unrolled_odeint``, extrapolated (``steps_costs``)."""

    def count(k: int) -> dict[str, float]:
        fn, arguments, backend = program(k)
        with unrolled_odeint(backend):
            return xla_costs(fn, *arguments)

    return steps_costs(count, steps)


@cache
def peak_rate(library: str, dtype: str) -> float:
    """The best achieved GFLOP/s of the forward matmuls for this library and dtype: the
    fastest of 10 calls per shape at batch 256 and 7,680, the best shape; measured once per
    process, torch on every core (its thread setting restored after)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(os.cpu_count() or 1)
    try:
        rates = []
        for batch, (k, n) in itertools.product((256, 7680), LAYERS):
            timing = time_repeats(matmul_call(library, dtype, batch, k, n), 10, budget_s=1.0)
            rates.append(2 * batch * k * n / timing.minimum / 1e9)
    finally:
        torch.set_num_threads(threads)
    return max(rates)


def machine_peak(dtype: str) -> float:
    """The machine's matmul bound for ``dtype``: the best ``peak_rate`` of the libraries
    installed (GFLOP/s), the rate every benchmark's FLOP bound divides by."""
    return max(peak_rate(library, dtype) for library in available_libraries())


def bound_columns(costs: Mapping[str, float], dtype: str, median_s: float) -> dict[str, float]:
    """A timed step's columns against its FLOP bound: each of ``costs`` (``COSTS`` keys, e.g.
    from ``xla_costs``) in units of 1e9 (``gflop``, ...), ``peak_gflops`` = ``machine_peak``,
    ``bound_s`` = flops / peak [s] and ``ratio`` = median_s / bound_s (1: at the roofline)."""
    peak = machine_peak(dtype)
    bound = costs["flops"] / (peak * 1e9)
    counts = {COSTS[key]: value / 1e9 for key, value in costs.items()}
    return counts | {"peak_gflops": peak, "bound_s": bound, "ratio": median_s / bound}


def measure(args: argparse.Namespace) -> list[dict[str, Any]]:
    """One row per library, torch thread count (jax: XLA's own threading), dtype, product and
    shape."""
    rows = []
    for library in args.libraries:
        for _, threads in library_cases(library, [1], args.threads):
            use_torch_threads(threads)
            cases = itertools.product(("float32", "float64"), args.products, args.batches, LAYERS)
            for dtype, product, batch, (k, n) in cases:
                call = matmul_call(library, dtype, batch, k, n, product)
                timing = time_repeats(call, args.repeats, budget_s=2.0)
                rows.append({
                    "library": library, "torch_threads": threads, "dtype": dtype,
                    "product": product, "batch": batch, "k": k, "n": n,
                    "repeats": timing.repeats, "median_s": timing.median, "min_s": timing.minimum,
                    "gflops": 2 * batch * k * n / timing.median / 1e9,
                })  # fmt: skip
    return rows


def best_rates(rows: Sequence[dict[str, Any]]) -> str:
    """The best median GFLOP/s per product, library and dtype over the rows, as text."""
    best: dict[str, dict[str, float]] = {}
    for row in rows:
        rates = best.setdefault(row["product"], {})
        key = f"{row['library']} {row['dtype']}"
        rates[key] = max(rates.get(key, 0.0), row["gflops"])
    return "; ".join(
        f"{product}: " + ", ".join(f"{key} {rate:.1f}" for key, rate in rates.items())
        for product, rates in best.items()
    )


def available_libraries() -> list[str]:
    """torch, and jax when installed."""
    return ["torch"] + (["jax"] if importlib.util.find_spec("jax") else [])


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.roofline", threads=[1, 2])
    parser.add_argument("--libraries", nargs="+", default=available_libraries())
    parser.add_argument("--batches", nargs="+", type=int, default=[256, 1024, 7680])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--products", nargs="+", choices=list(PRODUCTS), default=list(PRODUCTS))
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    rows = measure(run.args)
    bounds = ", ".join(f"{dtype} {machine_peak(dtype):.1f}" for dtype in ("float32", "float64"))
    run.write(
        BENCHMARK, "Roofline", rows, list(rows[0]),
        "one matmul of 2 batch k n FLOPs per row (`product`: forward (batch, k) @ (k, n), "
        "input-gradient (batch, n) @ (k, n)^T, weight-gradient (batch, k)^T @ (batch, n)), "
        f"median of up to {run.args.repeats} calls within 2 s; torch on `torch_threads` "
        "thread(s), jax (XLA CPU) with its own threads after compilation.",
        f"best achieved GFLOP/s (medians) per product: {best_rates(rows)}",
        "the machine's matmul bound (`machine_peak`: fastest forward call, either library, "
        f"every core), the rate the other benchmarks divide by: {bounds}",
    )  # fmt: skip


if __name__ == "__main__":
    main()
