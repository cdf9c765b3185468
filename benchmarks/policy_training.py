"""Policy training benchmark: a task trained on the exact plant, every controller.

For each controller (``oes``, ``pd_plus``, ``eb_pbc``, ``neural``) and each effort weight
eta, the policy is trained on the exact plant (``phbench.policy.training``: rk4, dt 0.02 s,
horizon ``--horizon``, ``--batch`` initial states per iteration, Adam, weight decay 1e-4,
dissipation regularizer on for the passive controllers) and evaluated on the true plant on
``--test`` seeded test initial states over T_eval = 5 s (``phbench.policy.evaluation``).
The gain baselines first search a coarse (kp, kd) grid (``phbench.policy.baselines``) and
are then refined by gradient steps. A reference row evaluates ``pd_plus`` with the seed's
gains kp = 12.29, kd = 6.30 (no training) when the task is the torsional swing-up (the
default; ``--system`` and ``--task`` pick another, ``--tag`` names the result files).

Reported per row: the three effort definitions (int |u|^2 dt, int |u|_1 dt, mean |u|),
mean and median terminal state error, mean position error, success rate (|q_T - q*| <
0.05 rad), the gains found, iterations, the final training loss and the wall time of
training (JAX: including compilation).

Usage::

    python -m benchmarks.policy_training [--backend jax] [--batch 64] [--iters-net 60]
        [--iters-gain 30] [--etas 1e-2 1e-3] [--test 200] [--out benchmarks/results]

writes ``<out>/policy-training-<YYYY-MM-DD>-<host>.csv`` and a ``.md`` beside it.
"""

from __future__ import annotations

import argparse
import itertools
import shlex
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import (
    cell_text,
    machine_summary,
    markdown_table,
    provenance,
    result_stem,
    write_csv,
    write_markdown,
)
from phbench import PortHamiltonian, default_registry
from phbench.controller import ControllerSettings
from phbench.optim import OptimizerSettings
from phbench.policy.baselines import gain_tree, grid_for_run, grid_search
from phbench.policy.costs import CostSettings
from phbench.policy.evaluation import evaluate_controller, summarize
from phbench.policy.training import PolicyObjective, PolicySettings, train_policy
from phbench.seeds import TEST_SEED
from phbench.simulate import sample_initial_states

BENCHMARK = "policy-training"
SEED_CASE = ("torsional", "swingup")  # the plant and task the seed's PD+ gains are for
CONTROLLERS = ("oes", "pd_plus", "eb_pbc", "neural")
SEED_GAINS = (12.29, 6.30)
COLUMNS = (
    "controller",
    "eta",
    "iters",
    "kp",
    "kd",
    "effort_u2",
    "effort_l1",
    "mean_abs_u",
    "terminal_error",
    "terminal_error_median",
    "success_rate",
    "test_cost",
    "train_wall_s",
)


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--system", default="torsional")
    parser.add_argument("--task", default="swingup")
    parser.add_argument("--tag", default="", help="appended to the result file names")
    parser.add_argument(
        "--dense-grid", type=int, default=0, help="N: check 1-joint gain rows on 2 N x N grids"
    )
    parser.add_argument("--backend", default="jax")
    parser.add_argument("--dtype", default="float64", choices=["float32", "float64"])
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--horizon", type=float, default=3.0)
    parser.add_argument("--iters-net", type=int, default=60)
    parser.add_argument("--iters-gain", type=int, default=30)
    parser.add_argument("--lr-net", type=float, default=5e-3)
    parser.add_argument("--lr-gain", type=float, default=0.1)
    parser.add_argument("--optimizer", default="adam", choices=["adam", "radam"])
    parser.add_argument(
        "--cosine", action="store_true", help="cosine-anneal the networks' lr to --final-lr"
    )
    parser.add_argument("--final-lr", type=float, default=1e-5)
    parser.add_argument("--clip", type=float, default=100.0, help="gradient-norm clipping")
    parser.add_argument("--etas", type=float, nargs="+", default=[1e-2, 1e-3])
    parser.add_argument("--test", type=int, default=200)
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def gains(params: Any) -> tuple[str, str]:
    """The per-joint gains of a gain controller as text, or empty for the networks."""
    if "log_kp" not in params:
        return "", ""
    return tuple(  # type: ignore[return-value]
        " ".join(f"{value:.3f}" for value in np.exp(params[key])) for key in ("log_kp", "log_kd")
    )


def run_case(
    args: argparse.Namespace, ph: PortHamiltonian, name: str, eta: float | None
) -> dict[str, Any]:
    """Train (unless eta is None: the seed-gain reference) and evaluate one controller."""
    registry = default_registry()
    system = ph.system
    task = system.task(args.task)
    is_gain = name in ("pd_plus", "eb_pbc")
    kp, kd = SEED_GAINS
    controller = registry.info("controller", name).factory(ControllerSettings(kp=kp, kd=kd))
    params = controller.init_params(np.random.default_rng(0), ph, task)
    row: dict[str, Any] = {"controller": name, "eta": "" if eta is None else f"{eta:g}"}
    iters, wall, loss, grid_best = 0, 0.0, float("nan"), ""
    if eta is not None:
        iters = args.iters_gain if is_gain else args.iters_net
        lr = args.lr_gain if is_gain else args.lr_net
        settings = PolicySettings(
            horizon=args.horizon,
            batch=args.batch,
            iters=iters,
            optimizer=OptimizerSettings(
                name=args.optimizer,
                lr=lr,
                weight_decay=1e-4,
                steps=iters if args.cosine and not is_gain and iters > 0 else None,
                final_lr=args.final_lr,
                clip=args.clip,
            ),
            cost=CostSettings(eta=eta),
        )
        objective = PolicyObjective(controller, ph, task, settings)
        start = time.perf_counter()
        if is_gain:
            params, grid = grid_search(objective, params, grid_for_run(iters, args.batch))
            best = min(grid, key=lambda entry: entry["loss"])
            grid_best = f"{best['kp']:g}/{best['kd']:g}"
        result = train_policy(objective, params)
        wall = time.perf_counter() - start
        params, loss = result.params, result.losses[-1] if result.losses else float("nan")
    else:
        params = gain_tree(params, kp, kd)
    episodes = evaluate_controller(controller, params, ph, task, count=args.test)
    kp_text, kd_text = gains(params)
    test_cost, dense = float("nan"), {}
    if eta is not None:
        # the task cost alone (no regularizer) of the test states: one cost for every row
        task_cost = replace(settings, cost=replace(settings.cost, dissipation=False))
        tester = PolicyObjective(controller, ph, task, task_cost)
        test_z0 = sample_initial_states(ph, task, args.test, TEST_SEED)
        test_cost = tester.evaluate(params, test_z0)
        if is_gain and args.dense_grid and ph.n == 1:
            dense = dense_grid_check(tester, params, test_z0, args.dense_grid, test_cost)
    row |= {
        "iters": iters,
        "grid_best_kp_kd": grid_best,
        "kp": kp_text,
        "kd": kd_text,
        **summarize(episodes),
        "test_cost": test_cost,
        **dense,
        "final_loss": loss,
        "train_wall_s": wall,
        "backend": args.backend,
        "batch": args.batch,
        "horizon_s": args.horizon,
        "test_states": args.test,
    }
    print(
        f"{name:8s} eta={row['eta']:6s} iters={iters:4d} u2={row['effort_u2']:9.3f} "
        f"err={row['terminal_error']:.3e} success={row['success_rate']:.3f} "
        f"kp={kp_text} kd={kd_text} wall={wall:.1f}s",
        flush=True,
    )
    return row


def dense_grid_check(
    objective: PolicyObjective, params: Any, z0: Any, points: int, reported: float
) -> dict[str, Any]:
    """The test cost (the task cost of ``objective`` on the test states ``z0``) over a dense
    log-spaced grid, ``points`` x ``points`` over kp in [0.1, 100], kd in [0.05, 50], then
    the same count over a grid one coarse cell around its best point: the best point found
    and how far below the reported gains' cost ``reported`` it is (negative: above)."""

    def scan(kp_range: tuple[float, float], kd_range: tuple[float, float]) -> dict[str, float]:
        grid = itertools.product(np.geomspace(*kp_range, points), np.geomspace(*kd_range, points))
        costs = (
            {"kp": kp, "kd": kd, "cost": objective.evaluate(gain_tree(params, kp, kd), z0)}
            for kp, kd in grid
        )
        return min(costs, key=lambda entry: entry["cost"])

    kp_range, kd_range = (0.1, 100.0), (0.05, 50.0)
    coarse = scan(kp_range, kd_range)

    def cell(best: float, bounds: tuple[float, float]) -> tuple[float, float]:
        """One coarse log-grid step either side of ``best``."""
        step = (bounds[1] / bounds[0]) ** (1 / (points - 1))
        return best / step, best * step

    fine = scan(cell(coarse["kp"], kp_range), cell(coarse["kd"], kd_range))
    best = min(coarse, fine, key=lambda entry: entry["cost"])
    return {
        "dense_points": 2 * points**2,
        "dense_best_kp": best["kp"],
        "dense_best_kd": best["kd"],
        "dense_best_cost": best["cost"],
        "dense_gap": (reported - best["cost"]) / reported,
    }


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    torch.set_num_threads(1)
    machine = provenance()
    registry = default_registry()
    backend = registry.backend(args.backend, dtype=args.dtype)
    ph = PortHamiltonian(registry.system(args.system), backend)
    start = time.perf_counter()
    rows = [run_case(args, ph, name, eta) for eta in args.etas for name in args.controllers]
    seed_case = (args.system, args.task) == SEED_CASE
    if seed_case:
        rows.append(run_case(args, ph, "pd_plus", None))
    total = time.perf_counter() - start
    rows = [machine | {"system": args.system, "task": args.task} | row for row in rows]
    stem = result_stem(
        BENCHMARK + (f"-{args.tag}" if args.tag else ""), machine["date"], machine["host"]
    )
    write_csv(args.out / f"{stem}.csv", rows)
    table = markdown_table(
        COLUMNS, [[cell_text(row[column]) for column in COLUMNS] for row in rows]
    )
    command = "python -m benchmarks.policy_training " + shlex.join(
        sys.argv[1:] if argv is None else argv
    )
    notes = (
        f"- command: `{command}`; total wall time {total:.0f} s\n"
        f"- {args.system} {args.task} on the exact plant, backend {args.backend} "
        f"({args.dtype}, CPU), "
        f"batch {args.batch}, training horizon {args.horizon:g} s, rk4 dt 0.02 s, "
        f"{args.optimizer} (networks: lr {args.lr_net:g}"
        f"{f' cosine to {args.final_lr:g}' if args.cosine else ''}, gradient norm clipped "
        f"to {args.clip:g}); evaluation "
        f"on {args.test} test states, T_eval 5 s."
        + (" The last row is pd_plus with the seed's gains (no training)." if seed_case else "")
        + " Gain baselines: 12 x 10 grid on 256 states, then gradient refinement."
    )
    checks = [
        f"- dense grid ({row['controller']}, eta {row['eta']}): {row['dense_points']} points, "
        f"best kp {row['dense_best_kp']:.3f}, kd {row['dense_best_kd']:.3f}, test cost "
        f"{row['dense_best_cost']:.5g} vs {row['test_cost']:.5g} for the reported gains "
        f"({100 * row['dense_gap']:.2f} % below)"
        for row in rows
        if "dense_gap" in row
    ]
    sections = [machine_summary(machine), notes, table] + (["\n".join(checks)] if checks else [])
    write_markdown(args.out / f"{stem}.md", "Policy training", sections)
    print(f"wrote {args.out / stem}.csv/.md in {total:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
