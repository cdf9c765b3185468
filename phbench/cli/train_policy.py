"""``phbench train-policy``: train a controller on the exact plant, evaluate it, save it.

The policy cost of the task (``phbench.policy.costs``) is minimized by backpropagation
through rk4 rollouts of the plant (``phbench.policy.training``); controllers with
``gain_parameters`` (the baselines ``pd_plus``, ``eb_pbc``) first search a coarse gain grid
(``phbench.policy.baselines``).
Writes ``params.npz`` (one array per parameter, keys like ``potential/0/w``; no pickles) and
``episodes.parquet`` (one row per test episode on the true plant, T_eval = 5 s by default) into
``--out``, and prints a one-screen summary.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from phbench.cli.arguments import add_run_arguments, checked_options
from phbench.controller import DAMPINGS
from phbench.errors import PhbenchError
from phbench.nn import flatten_tree
from phbench.registry import default_registry

DEFAULT_FOLDER = Path("results") / "train-policy"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train-policy", help="train a controller on the exact plant and evaluate it"
    )
    add_run_arguments(parser, controller=True, dtype="float32")
    parser.add_argument("--iters", type=int, default=200, help="optimizer steps")
    parser.add_argument("--batch", type=int, default=64, help="initial states per step")
    parser.add_argument("--horizon", type=float, default=3.0, help="training horizon T (s)")
    parser.add_argument("--lr", type=float, help="learning rate (default 3e-3 nets, 0.1 gains)")
    parser.add_argument("--no-cosine", action="store_true", help="constant learning rate")
    parser.add_argument("--clip", type=float, default=100.0, help="gradient-norm clipping")
    parser.add_argument("--energy-scale", type=float, default=2.0, help="oes: V* unit")
    parser.add_argument("--eta", type=float, default=1e-3, help="effort weight")
    parser.add_argument("--no-dissipation", action="store_true", help="drop L_diss")
    parser.add_argument("--adjoint", action="store_true", help="gradients by the adjoint")
    parser.add_argument("--damping", default="tz", choices=DAMPINGS, help="oes: K*(t,z)/K*(z)/K")
    parser.add_argument("--test", type=int, default=200, help="test initial states")
    parser.add_argument("--eval-T", type=float, default=5.0, help="evaluation horizon (s)")
    parser.add_argument("--out", type=Path, help=f"output folder (default {DEFAULT_FOLDER}/..)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.colearn.steps import initial_policy, phi_step
    from phbench.core import PortHamiltonian
    from phbench.policy.evaluation import evaluate_controller, summarize
    from phbench.sweep.policy_kind import PolicyOptions

    if args.test < 1:
        raise PhbenchError(f"--test must be at least 1, got {args.test}")
    registry = default_registry()
    system = registry.system(args.system)
    task = system.task(args.task)
    backend = registry.backend(args.backend, dtype=args.dtype, device=args.device)
    ph = PortHamiltonian(system, backend)
    options = checked_options(
        PolicyOptions,
        controller=args.controller,
        damping=args.damping,
        energy_scale=args.energy_scale,
        iters=args.iters,
        batch=args.batch,
        horizon=args.horizon,
        lr=args.lr,
        cosine=not args.no_cosine,
        clip=args.clip,
        eta=args.eta,
        dissipation=not args.no_dissipation,
        test=args.test,
        eval_horizon=args.eval_T,
        adjoint=args.adjoint,
    )
    controller = options.make_controller()
    settings = options.policy_settings(args.seed)
    lr = settings.optimizer.lr
    params = initial_policy(controller, ph, task, settings, args.seed, gain_grid=True)
    result = phi_step(controller, ph, task, settings, params, 0)
    episodes = evaluate_controller(
        controller, result.params, ph, task, count=args.test, horizon=args.eval_T
    )

    out = args.out or DEFAULT_FOLDER / f"{system.name}-{args.task}-{args.controller}"
    out.mkdir(parents=True, exist_ok=True)
    np.savez(out / "params.npz", **flatten_tree(result.params))
    episodes.to_parquet(out / "episodes.parquet", index=False)

    summary = summarize(episodes)
    print(f"{controller.name} on {system!r} ({args.task}), {backend!r}")
    first = f"{result.losses[0]:.5g}" if result.losses else "-"
    last = f"{result.losses[-1]:.5g}" if result.losses else "-"
    print(
        f"{args.iters} steps x {args.batch} states, T = {args.horizon:g} s, lr {lr:g}: "
        f"loss {first} -> {last} in {result.wall_s:.1f} s"
    )
    if controller.gain_parameters:
        for key in ("log_kp", "log_kd"):
            print(f"{key[4:]} = " + " ".join(f"{v:.4g}" for v in np.exp(result.params[key])))
    print(f"evaluation on the true plant, {args.test} test states, T = {args.eval_T:g} s:")
    for key, value in summary.items():
        print(f"  {key:22s} {value:.5g}")
    print(f"-> {out}/params.npz, {out}/episodes.parquet")
    return 0
