"""Arguments shared by the commands that run one experiment (simulate, fit-model,
train-policy, colearn): the system, optionally the controller, and the backend."""

from __future__ import annotations

import argparse
from typing import Any

from pydantic import BaseModel

from phbench.backend import DTYPES
from phbench.errors import PhbenchError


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


def checked_options(model: type[BaseModel], **values: Any) -> Any:
    """``model`` validated from command-line values; a bad value is a one-line error
    naming its option (``--energy-scale: ...``)."""
    from pydantic import ValidationError

    from phbench.sweep.config import describe

    try:
        return model.model_validate(values)
    except ValidationError as error:
        key, text = describe(error, model)
        raise PhbenchError(f"--{key.replace('_', '-')}: {text}") from None
