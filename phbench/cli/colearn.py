"""``phbench colearn SYSTEM CONTROLLER``: co-learn a pH model and a controller, or train on
the exact / perturbed plant (``--paradigm``), and evaluate on the true plant.

Prints one progress line per phase to stderr (phase, iteration, loss, elapsed and time
left) and writes into ``--out``: ``iterations.parquet``, ``model_error.parquet``,
``curves.parquet`` and ``episodes.parquet`` (``phbench.colearn.loop.ColearnResult``),
``policy.npz`` (controller parameters, keys like ``potential/0/w``) and, for the learned
paradigm, ``model.npz`` (``phbench.models.io.save_model``). No pickles.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from phbench.cli.arguments import add_run_arguments
from phbench.colearn.paradigms import PARADIGMS
from phbench.nn import flatten_tree
from phbench.registry import default_registry

DEFAULT_FOLDER = Path("results") / "colearn"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "colearn", help="co-learn a pH model and a controller; evaluate on the true plant"
    )
    add_run_arguments(parser, controller=True, dtype="float32")
    parser.add_argument("--iters", type=int, default=3, help="K, outer iterations (default 3)")
    parser.add_argument("--paradigm", default="learned", choices=PARADIGMS)
    parser.add_argument("--mode", default="alternating", choices=("alternating", "joint"))
    parser.add_argument("--policy-iters", type=int, default=200, help="steps per phi-step")
    parser.add_argument("--batch", type=int, default=64, help="initial states per policy step")
    parser.add_argument("--horizon", type=float, default=3.0, help="policy training T (s)")
    parser.add_argument("--warmup-epochs", type=int, default=100)
    parser.add_argument("--refit-epochs", type=int, default=30)
    parser.add_argument("--warmup-states", type=int, default=64, help="x 5^m step inputs")
    parser.add_argument("--model-hidden", type=int, default=64, help="NeuralPH layer width")
    parser.add_argument("--mix", type=float, default=0.5, help="policy-excited data fraction")
    parser.add_argument("--test", type=int, default=200, help="test initial states")
    parser.add_argument("--out", type=Path, help=f"output folder (default {DEFAULT_FOLDER}/..)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.colearn.progress import PhaseProgress
    from phbench.models.io import save_model
    from phbench.sweep.colearn_kind import ColearnOptions, run_options

    options = ColearnOptions(
        controller=args.controller,
        paradigm=args.paradigm,
        mode=args.mode,
        rounds=args.iters,
        iters=args.policy_iters,
        batch=args.batch,
        horizon=args.horizon,
        warmup_epochs=args.warmup_epochs,
        refit_epochs=args.refit_epochs,
        warmup_states=args.warmup_states,
        model_hidden=args.model_hidden,
        mix=args.mix,
        test=args.test,
        record_states=min(8, args.test),
    )
    registry = default_registry()
    system = registry.system(args.system)
    task = system.task(args.task)
    backend = registry.backend(args.backend, dtype=args.dtype, device=args.device)
    learned = args.paradigm == "learned"
    phases = options.colearn_settings(args.seed).phases() if learned else 1
    progress = PhaseProgress(phases, args.iters if learned else 0)
    result = run_options(options, system, task, backend, args.seed, progress)

    out = (
        args.out or DEFAULT_FOLDER / f"{system.name}-{args.task}-{args.controller}-{args.paradigm}"
    )
    out.mkdir(parents=True, exist_ok=True)
    for name in ("iterations", "model_error", "curves", "episodes"):
        getattr(result, name).to_parquet(out / f"{name}.parquet", index=False)
    np.savez(out / "policy.npz", **flatten_tree(result.policy_params))
    if result.model_params is not None:
        settings = options.colearn_settings(args.seed).model
        save_model(out / "model.npz", system.name, settings, result.model_params)
    summary = ["phase", "iteration", "loss", "effort_u2", "terminal_error", "success_rate"]
    print(result.iterations[summary].to_string(index=False))
    if result.status != "ok":
        print(f"status {result.status}: {result.message}")
    print(f"-> {out}")
    return 0
