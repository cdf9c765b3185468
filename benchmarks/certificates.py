"""Certificates under model mismatch: xi and the predicted bound against measured errors.

For each system, a gain controller (``pd_plus``) is trained on the plant perturbed by
``scale`` x the seed's relative errors (stiffness +12.56 %, damping +8.17 %, inertia
+11.31 %, potential +16.44 %; scale 0 is the exact plant) with the sweep's ``policy`` options
(gain grid on 256 states, then ``--iters`` gradient steps, eta ``--eta``), evaluated on the
TRUE plant over ``--test`` seeded states for 5 s, and certified (``phbench.certify``, the
defaults of a run). One row per (system, scale): xi, eps, eps_diss, the bound r, the
certified share of D, held fraction, counterexamples, and the measured mean / max terminal
errors ||z_T - z*||.

Usage::

    python -m benchmarks.certificates [--systems torsional two_link] [--scales 0 0.5 1 2]
        [--iters 60] [--test 200] [--batch 64] [--horizon 3] [--no-grid]
        [--out benchmarks/results]

writes ``<out>/certificates-<YYYY-MM-DD>-<host>.csv`` and a ``.md`` beside it.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from benchmarks.common import (
    provenance,
    write_results,
)
from phbench.experiments.policy import PolicyOptions
from phbench.policy.paradigms import SEED_PERTURBATION
from phbench.registry import default_registry

BENCHMARK = "certificates"
CHECKS = {
    "xi": "true",
    "eps": "true",
    "eps_diss": "design",
    "bound": "true",
    "certified_fraction": "true",
    "held_fraction": "true",
    "counterexamples": "true",
}
COLUMNS = (
    "system",
    "scale",
    "kp",
    "kd",
    "xi",
    "eps",
    "eps_diss",
    "bound",
    "terminal_error",
    "terminal_error_max",
    "success_rate",
    "held_fraction",
    "counterexamples",
    "seconds",
)


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.certificates")
    parser.add_argument("--systems", nargs="+", default=["torsional", "two_link"])
    parser.add_argument("--scales", nargs="+", type=float, default=[0.0, 0.5, 1.0, 2.0])
    parser.add_argument("--controller", default="pd_plus")
    parser.add_argument("--iters", type=int, default=60)
    parser.add_argument("--eta", type=float, default=1e-2)
    parser.add_argument("--test", type=int, default=200)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--horizon", type=float, default=3.0, help="training horizon (s)")
    parser.add_argument("--no-grid", action="store_true", help="skip the gain grid")
    parser.add_argument("--backend", default="jax")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def run_case(args: argparse.Namespace, name: str, scale: float) -> dict[str, Any]:
    """Train on the scaled perturbation, evaluate on the truth, certify: one row."""
    registry = default_registry()
    system = registry.system(name)
    task = system.task("swingup")
    errors = {role: scale * value for role, value in SEED_PERTURBATION.items()}
    options = PolicyOptions(
        controller=args.controller,
        paradigm="exact" if scale == 0 else "perturbed",
        perturbation=None if scale == 0 else errors,
        iters=args.iters,
        eta=args.eta,
        test=args.test,
        batch=args.batch,
        horizon=args.horizon,
        gain_grid=not args.no_grid,
    )
    backend = registry.backend(args.backend, dtype="float32")
    start = time.perf_counter()
    result = options.train_on_known_plant(system, task, backend, 0)
    table = options.certificate_table(system, task, result)
    seconds = time.perf_counter() - start
    values = {
        check: float(table.query("check == @check and model == @model")["value"].iloc[0])
        for check, model in CHECKS.items()
    }
    summary = result.iterations.iloc[-1]
    params = result.policy_params
    return {
        "system": name,
        "scale": scale,
        "kp": " ".join(f"{value:.3f}" for value in torch.tensor(params["log_kp"]).exp().tolist()),
        "kd": " ".join(f"{value:.3f}" for value in torch.tensor(params["log_kd"]).exp().tolist()),
        **values,
        "terminal_error": float(summary["terminal_error"]),
        "terminal_error_max": float(result.episodes["terminal_error"].max()),
        "success_rate": float(summary["success_rate"]),
        "seconds": seconds,
    }


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    torch.set_num_threads(1)
    machine = provenance()
    start = time.perf_counter()
    rows = [run_case(args, name, scale) for name in args.systems for scale in args.scales]
    total = time.perf_counter() - start
    notes = (
        f"- command: `python -m benchmarks.certificates {shlex.join(arguments)}`; total wall "
        f"time {total:.0f} s\n"
        f"- {args.controller} trained on the plant perturbed by scale x the seed's errors "
        f"(scale 0: exact), eta {args.eta:g}, gain grid then {args.iters} steps, "
        f"{args.backend} float32; evaluated on the true plant, {args.test} states, 5 s; "
        "certificate on torch float64 (201^2 grid for n = 1, 32,768 Halton points for n = 2, "
        "x 7 times; rho 1e-3). terminal_error: mean ||z_T - z*||; bound: "
        "sqrt((xi + eps_diss) / rho)."
    )
    title = "Certificates under model mismatch"
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, title, notes))
    print(f"wrote {args.out}/{BENCHMARK}-*.csv/.md in {total:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
