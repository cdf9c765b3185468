"""Arguments shared by the commands that run one experiment (simulate, fit-model,
train-policy, colearn): the system, optionally the controller, and the backend."""

from __future__ import annotations

import argparse

from phbench.backend import DTYPES


def add_run_arguments(
    parser: argparse.ArgumentParser,
    *,
    controller: bool = False,
    backend: str = "jax",
    dtype: str = "float64",
) -> None:
    """SYSTEM [CONTROLLER] --task --backend --dtype --device --seed, with these defaults."""
    parser.add_argument("system", help="system plugin name (see `phbench list`)")
    if controller:
        parser.add_argument("controller", help="controller plugin name (see `phbench list`)")
    parser.add_argument("--task", default="swingup", help="regulation or swingup (default)")
    parser.add_argument(
        "--backend", default=backend, help=f"backend plugin name (default {backend})"
    )
    parser.add_argument("--dtype", default=dtype, choices=DTYPES, help=f"default {dtype}")
    parser.add_argument("--device", default="cpu", help="cpu (default), cuda or gpu")
    parser.add_argument("--seed", type=int, default=0)
