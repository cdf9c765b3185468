"""``phbench simulate``: roll a plant out under a constant input and write the trajectories.

A small real use of the core: initial states from a task's distribution, rk4 or dopri5 on
the chosen backend, a tidy table (Parquet, or CSV by extension) and a one-screen summary
with the energy balance.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from phbench.backend import METHODS, time_grid
from phbench.cli.arguments import add_run_arguments
from phbench.errors import PhbenchError
from phbench.registry import default_registry

DEFAULT_FOLDER = Path("results") / "simulate"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "simulate", help="roll a system out under a constant input and write a trajectory table"
    )
    add_run_arguments(parser, backend="torch")
    parser.add_argument("--batch", type=int, default=4, help="number of initial states")
    parser.add_argument("--u", type=float, default=0.0, help="constant input on every channel")
    parser.add_argument("--T", type=float, default=5.0, help="horizon in seconds")
    parser.add_argument("--dt", type=float, default=0.01, help="step / output interval (s)")
    parser.add_argument("--method", default="rk4", choices=METHODS)
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a system parameter (repeatable)",
    )
    parser.add_argument(
        "--out", type=Path, help=f"output file, .parquet or .csv (default {DEFAULT_FOLDER}/)"
    )
    parser.set_defaults(run=run)


def _parse_parameters(pairs: list[str]) -> dict[str, float]:
    values: dict[str, float] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name:
            raise PhbenchError(f"--param expects NAME=VALUE, got {pair!r}")
        try:
            values[name.strip()] = float(text)
        except ValueError:
            raise PhbenchError(f"--param {name}: {text!r} is not a number") from None
    return values


def _write(table, path: Path) -> None:  # type: ignore[no-untyped-def]
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise PhbenchError(f"--out must end in .parquet or .csv, got {path.name!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    if suffix == ".csv":
        table.to_csv(temporary, index=False)
    else:
        table.to_parquet(temporary, index=False)
    temporary.replace(path)


def run(args: argparse.Namespace) -> int:
    from phbench.core import PortHamiltonian
    from phbench.simulate import constant_input_rollout, sample_initial_states, trajectory_table

    if args.batch < 1:
        raise PhbenchError(f"--batch must be at least 1, got {args.batch}")
    ts = time_grid(args.T, args.dt)
    registry = default_registry()
    system = registry.system(args.system, **_parse_parameters(args.param))
    backend = registry.backend(args.backend, dtype=args.dtype, device=args.device)
    out = args.out or DEFAULT_FOLDER / f"{system.name}-{backend.name}.parquet"

    ph = PortHamiltonian(system, backend)
    z0 = sample_initial_states(ph, system.task(args.task), args.batch, args.seed)
    u = backend.asarray(np.full((args.batch, system.m), args.u))
    traj = constant_input_rollout(ph, ts, method=args.method)(z0, u)
    table = trajectory_table(ph, ts, traj, u)
    _write(table, out)

    energy = table.pivot(index="t", columns="trajectory", values="H")
    drift = ((energy - energy.iloc[0]).abs() / energy.iloc[0].abs()).max()
    print(f"{system!r} on {backend!r}, task {args.task}, u = {args.u:g}, method {args.method}")
    print(f"{args.batch} trajectories x {len(ts)} times over {args.T:g} s -> {out}")
    print("trajectory   H(0) [J]    H(T) [J]   max |H(t)-H(0)|/|H(0)|")
    for k in energy.columns:
        print(f"{k:>10d} {energy[k].iloc[0]:11.5f} {energy[k].iloc[-1]:11.5f} {drift[k]:24.3e}")
    return 0
