"""``phbench fit-model``: learn a structured pH model of a plant from step-excited data.

Collects step-excited trajectories from the plant (``phbench.models.step_excitation``),
fits a ``NeuralPH`` (``phbench.models.fit``), evaluates it against the plant
(``phbench.models.evaluation``) and writes into the output folder (default
``results/fit-model/<system>-<backend>/``):

- ``model.npz``: the fitted parameters and settings (``phbench.models.save_model``);
- ``history.parquet``: one row per epoch (train/validation loss, lr, seconds);
- ``rollout_error.parquet``: Err(t) and the plain error, one row per t;
- ``component_error.parquet``: M^-1, grad V, g, D errors per grid point;

and prints a one-screen summary.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from phbench.cli.arguments import add_run_arguments
from phbench.errors import PhbenchError
from phbench.registry import default_registry

DEFAULT_FOLDER = Path("results") / "fit-model"


def _widths(text: str) -> tuple[int, ...]:
    """'300,300,300' -> (300, 300, 300); a PhbenchError names a bad value."""
    try:
        widths = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise PhbenchError(f"layer widths must be comma-separated integers, got {text!r}") from None
    if any(width < 1 for width in widths):
        raise PhbenchError(f"layer widths must be positive, got {text!r}")
    return widths


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "fit-model", help="learn a structured pH model of a system from trajectory data"
    )
    add_run_arguments(parser, dtype="float32")
    parser.add_argument("--trajectories", type=int, default=512, help="initial states")
    parser.add_argument("--noise", type=float, default=0.0, help="measurement noise std")
    parser.add_argument("--observation", default="momentum", choices=["momentum", "velocity"])
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--loss", default="derivative", choices=["derivative", "rollout"])
    parser.add_argument("--optimizer", default="adam", choices=["adam", "radam"])
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--damping", default="constant", choices=["constant", "state", "none"])
    parser.add_argument(
        "--no-spring",
        dest="spring",
        action="store_false",
        help="no learned joint spring 1/2 k q^2 in V for non-periodic coordinates",
    )
    parser.add_argument(
        "--raw-angles",
        action="store_true",
        help="feed non-periodic angles to the networks as q/pi too, not only (cos q, sin q)",
    )
    parser.add_argument("--mass-hidden", type=_widths, default=(300, 300, 300))
    parser.add_argument("--potential-hidden", type=_widths, default=(50, 50))
    parser.add_argument("--input-hidden", type=_widths, default=(400, 400))
    parser.add_argument("--eval-states", type=int, default=512)
    parser.add_argument("--eval-T", type=float, default=3.0, help="evaluation horizon (s)")
    parser.add_argument("--out", type=Path, help=f"output folder (default {DEFAULT_FOLDER}/...)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from phbench.models import NeuralPHSettings, TrainSettings, save_model
    from phbench.models.evaluation import component_summary
    from phbench.models.study import DataSettings, EvalSettings, learn_model

    for name in ("trajectories", "epochs", "batch_size", "eval_states"):
        if getattr(args, name) < 1:
            flag = "--" + name.replace("_", "-")
            raise PhbenchError(f"{flag} must be at least 1, got {getattr(args, name)}")
    registry = default_registry()
    system = registry.system(args.system)
    backend = registry.backend(args.backend, dtype=args.dtype, device=args.device)
    task = system.task(args.task)
    out = args.out or DEFAULT_FOLDER / f"{system.name}-{backend.name}"
    settings = NeuralPHSettings(
        mass_hidden=args.mass_hidden,
        potential_hidden=args.potential_hidden,
        input_hidden=args.input_hidden,
        damping=args.damping,
        spring=args.spring,
        raw_angles=args.raw_angles,
    )
    train = TrainSettings(
        loss=args.loss,
        epochs=args.epochs,
        batch_size=args.batch_size,
        optimizer=args.optimizer,
        lr=args.lr,
        seed=args.seed,
    )
    data_settings = DataSettings(
        args.trajectories, observation=args.observation, noise_std=args.noise
    )
    study = learn_model(
        system,
        task,
        backend,
        settings,
        train,
        data_settings,
        EvalSettings(args.eval_states, args.eval_T),
        args.seed,
    )
    result, errors = study.fit, study.rollout_error

    out.mkdir(parents=True, exist_ok=True)
    save_model(out / "model.npz", system.name, settings, result.params)
    result.history.to_parquet(out / "history.parquet", index=False)
    errors.to_parquet(out / "rollout_error.parquet", index=False)
    study.component_error.to_parquet(out / "component_error.parquet", index=False)

    last = errors.iloc[-1]
    print(f"{system!r} on {backend!r}: {len(study.data)} trajectories ({args.observation})")
    print(f"fit: {result.status} ({result.message}) in {result.seconds:.1f} s")
    if len(result.history):
        first = result.history.iloc[0]
        print(f"validation loss {first['val_loss']:.4g} (epoch 1) -> {result.best_val_loss:.4g}")
    print(
        f"Err({last['t']:g} s) mean {last['err_mean']:.4f} "
        f"[{last['err_lo']:.4f}, {last['err_hi']:.4f}]; plain {last['plain_mean']:.4f}"
    )
    print(f"component relative RMS errors (raw / aligned, scale c = {study.scale:.4f}):")
    for _, row in component_summary(study.component_error).iterrows():
        print(f"  {row['component']:>15} {row['raw_relative']:.4f} / {row['aligned_relative']:.4f}")
    stiffness = study.model.with_params(result.params).stiffness()
    if len(stiffness):
        print("learned spring stiffness: " + " ".join(f"{k:.4f}" for k in stiffness))
    print(f"wrote {out}/")
    return 0 if result.status != "diverged" else 1
