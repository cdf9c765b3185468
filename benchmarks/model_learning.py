"""Learning structured pH models from step-excited data: accuracy and training time.

What is measured, per plant and backend:

1. Data: ``--trajectories`` initial states from the plant's ``swingup`` task
   (q0 ~ U([-2 pi, 2 pi]^n), qdot0 ~ U([-pi, pi]^n)) x every constant input of
   ``phbench.models.input_levels`` (5 levels; the 5^m grid for m > 1), 0.15 s at dt = 0.01 s,
   observed as (q, p), no noise (``phbench.models.step_excitation``).
2. Fit: ``phbench.models.fit`` with the derivative-matching loss, Adam, lr 1e-3, weight
   decay 1e-4, cosine annealing to 1e-6 over ``--epochs`` epochs (early stopping with
   patience ``--patience``), 20 % of the trajectories for validation, minibatches of
   ``--batch-size``. Network widths: the paper's (M^-1 300-300-300, g 400-400, V 50-50,
   tanh) unless ``--width-scale`` shrinks them; constant softplus-diagonal damping; the
   default structure of ``NeuralPHSettings`` (non-periodic angles enter the networks as
   (cos q, sin q), plus the learned joint spring 1/2 k q^2 in V; ``--raw-angles`` and
   ``--no-spring`` give q/pi features, the latter also without the spring).
   ``train_s`` is the wall time of the fit (JAX compilation included).
3. Evaluation: 512 fresh initial states (seed 12345) rolled out unforced for 3 s (rk4,
   dt = 0.01 s) on the plant and on the model: the mean and the 2.5-97.5 % band of
   Err(t) = ||z - z_hat|| / ||z + z_hat|| and the plain ||z - z_hat|| / ||z|| at t = 1, 2,
   3 s; relative RMS errors of M^-1, grad V, g and D on a grid over the q box (41 points
   per axis for n = 1, 21 for n = 2), raw and after the scale c is fitted out
   (``phbench.models.evaluation``).

Usage::

    python -m benchmarks.model_learning [--systems torsional planar two_link]
        [--backends jax] [--dtype float32] [--trajectories 512] [--epochs 100]
        [--width-scale 1.0] [--tag NAME] [--out benchmarks/results]

writes ``<out>/model-learning-<YYYY-MM-DD>-<host>[-<tag>].csv`` (one row per plant and backend),
``...-err.csv`` (Err(t) per plant, backend and t) and a ``.md`` report beside them.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

from benchmarks.common import machine_summary, markdown_table, provenance, result_stem, write_csv
from phbench import PortHamiltonian, default_registry
from phbench.models import TrainSettings, fit
from phbench.models.data import step_excitation
from phbench.models.evaluation import (
    component_error_table,
    component_summary,
    q_grid,
    relative_errors,
    rollout_error_table,
    rollouts,
)
from phbench.nn import tree_map
from phbench.simulate import sample_initial_states

EVAL_SEED = 12345
EVAL_TIMES = (1.0, 2.0, 3.0)


def scaled(widths: tuple[int, ...], scale: float) -> tuple[int, ...]:
    return tuple(max(4, round(w * scale)) for w in widths)


def run_case(system_name: str, backend_name: str, args: argparse.Namespace) -> dict[str, Any]:
    """Collect, fit and evaluate one plant on one backend; one result row and Err(t)."""
    registry = default_registry()
    system = registry.system(system_name)
    backend = registry.backend(backend_name, dtype=args.dtype)
    plant = PortHamiltonian(system, backend)
    task = system.task("swingup")
    data = step_excitation(plant, task, args.trajectories, seed=args.seed)
    defaults = NeuralPHSettings()
    settings = NeuralPHSettings(
        spring=args.spring,
        raw_angles=args.raw_angles,
        mass_hidden=scaled(defaults.mass_hidden, args.width_scale),
        potential_hidden=scaled(defaults.potential_hidden, args.width_scale),
        input_hidden=scaled(defaults.input_hidden, args.width_scale),
    )
    model = NeuralPH(system, settings, init_params(system, settings, args.seed))
    train = TrainSettings(
        epochs=args.epochs,
        batch_size=args.batch_size,
        patience=args.patience,
        seed=args.seed,
    )
    result = fit(model, data, backend, train)
    learned = PortHamiltonian(model.with_params(tree_map(backend.asarray, result.params)), backend)

    z0 = backend.to_numpy(sample_initial_states(plant, task, args.eval_states, EVAL_SEED))
    ts, z, z_hat = rollouts(plant, learned, z0, args.eval_T, 0.01, data.observation)
    err, plain = relative_errors(z, z_hat, system.periodic)
    table = rollout_error_table(ts, err, plain)
    grid = q_grid(task, 41 if system.n == 1 else 21)
    components, scale = component_error_table(plant, learned, grid)
    summary = component_summary(components).set_index("component")

    row: dict[str, Any] = {
        "system": system_name,
        "backend": backend_name,
        "dtype": args.dtype,
        "width_scale": args.width_scale,
        "mass_hidden": "-".join(map(str, settings.mass_hidden)),
        "input_hidden": "-".join(map(str, settings.input_hidden)),
        "potential_hidden": "-".join(map(str, settings.potential_hidden)),
        "initial_states": args.trajectories,
        "trajectories": len(data),
        "samples": int(data.z.shape[0] * data.z.shape[1]),
        "epochs_run": len(result.history),
        "status": result.status,
        "train_s": round(result.seconds, 1),
        "first_val_loss": float(result.history["val_loss"].iloc[0]),
        "best_val_loss": result.best_val_loss,
        "scale_c": scale,
        "stiffness": " ".join(f"{k:.4f}" for k in model.with_params(result.params).stiffness()),
        "damping_diag": " ".join(
            f"{d:.4f}"
            for d in model.with_params(result.params)
            .damping(np, np.zeros((1, system.n)))[0]
            .diagonal()
        ),
        "true_damping_diag": " ".join(
            f"{d:.4f}" for d in system.damping(np, np.zeros((1, system.n)))[0].diagonal()
        ),
    }
    for t in EVAL_TIMES:
        k = int(np.argmin(np.abs(ts - t)))
        row[f"err_mean_{t:g}s"] = float(table["err_mean"].iloc[k])
        row[f"err_hi_{t:g}s"] = float(table["err_hi"].iloc[k])
        row[f"plain_mean_{t:g}s"] = float(table["plain_mean"].iloc[k])
    for name in summary.index:
        row[f"{name}_raw"] = float(summary.loc[name, "raw_relative"])
        row[f"{name}_aligned"] = float(summary.loc[name, "aligned_relative"])
    table.insert(0, "backend", backend_name)
    table.insert(0, "system", system_name)
    print(
        f"{system_name:>10} {backend_name:>5}: {result.status}, {len(result.history)} epochs "
        f"in {result.seconds:.0f} s, Err(3 s) mean {row['err_mean_3s']:.4f}",
        flush=True,
    )
    return {"row": row, "table": table}


def report(rows: Sequence[dict[str, Any]], command: str) -> str:
    header = [
        "system",
        "backend",
        "widths (M,g,V)",
        "trajectories",
        "epochs",
        "status",
        "train s",
        "Err 1 s",
        "Err 3 s (97.5 %)",
        "plain 3 s",
        "M^-1 raw/aligned",
        "grad V raw/aligned",
        "g raw/aligned",
        "c",
        "spring k",
        "D learned (true)",
    ]
    lines = []
    for r in rows:
        lines.append(
            [
                r["system"],
                r["backend"],
                f"{r['mass_hidden']}, {r['input_hidden']}, {r['potential_hidden']}",
                str(r["trajectories"]),
                str(r["epochs_run"]),
                r["status"],
                f"{r['train_s']:.0f}",
                f"{r['err_mean_1s']:.4f}",
                f"{r['err_mean_3s']:.4f} ({r['err_hi_3s']:.3f})",
                f"{r['plain_mean_3s']:.4f}",
                f"{r['mass_inv_raw']:.3f}/{r['mass_inv_aligned']:.3f}",
                f"{r['grad_potential_raw']:.3f}/{r['grad_potential_aligned']:.3f}",
                f"{r['input_matrix_raw']:.3f}/{r['input_matrix_aligned']:.3f}",
                f"{r['scale_c']:.3f}",
                r["stiffness"] or "-",
                f"{r['damping_diag']} ({r['true_damping_diag']})",
            ]
        )
    return "\n\n".join(
        [
            f"Command: `{command}`",
            markdown_table(header, lines),
            "Err = mean over 512 unforced 3 s rollouts of ||z - z_hat|| / ||z + z_hat||; "
            "the 97.5 % quantile in brackets; plain = ||z - z_hat|| / ||z||. Component "
            "errors: relative RMS on the q grid, raw / after the scale c is fitted out. "
            "spring k: the learned joint-spring stiffnesses (N m/rad; ``NeuralPHSettings.spring``,"
            " on for non-periodic coordinates); D: the learned constant damping diagonal.",
        ]
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--systems", nargs="+", default=["torsional", "planar", "two_link"])
    parser.add_argument("--backends", nargs="+", default=["jax"])
    parser.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    parser.add_argument("--trajectories", type=int, default=512, help="initial states")
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--patience", type=int, default=20)
    parser.add_argument("--width-scale", type=float, default=1.0)
    parser.add_argument("--no-spring", dest="spring", action="store_false")
    parser.add_argument("--raw-angles", action="store_true")
    parser.add_argument("--eval-states", type=int, default=512)
    parser.add_argument("--eval-T", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tag", default="", help="suffix of the result file names")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    command = shlex.join(["python", "-m", "benchmarks.model_learning", *(argv or sys.argv[1:])])

    machine = provenance()
    results = [run_case(s, b, args) for s in args.systems for b in args.backends]
    rows = [machine | result["row"] for result in results]
    stem = result_stem("model-learning", machine["date"], machine["host"])
    stem = f"{stem}-{args.tag}" if args.tag else stem
    write_csv(args.out / f"{stem}.csv", rows)
    pd.concat([result["table"] for result in results]).to_csv(
        args.out / f"{stem}-err.csv", index=False
    )
    text = "\n\n".join(
        [
            "# Learning pH models from step-excited data",
            machine_summary(machine),
            report(rows, command),
        ]
    )
    (args.out / f"{stem}.md").write_text(text + "\n")
    print(f"wrote {args.out / stem}.csv, -err.csv and .md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
