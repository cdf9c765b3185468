"""The single-run commands (``phbench simulate``, ``fit-model``, ``train-policy``,
``colearn``), generated from the experiment kinds that declare a ``command``.

A single run is a sweep of one run. Its arguments are the fields of a sweep config's
``base``: ``SYSTEM``, then the kind's required options as positionals (``CONTROLLER`` of
``train-policy``), ``--task``, ``--param NAME=VALUE`` (a system parameter, repeatable),
``--backend``, ``--dtype``, ``--device`` and ``--seed``, with a sweep's defaults; then one
flag per option of the kind's options model, named as its YAML key (``--eval_horizon``,
also spelt ``--eval-horizon``), its help text the field's description, its default the
model's. The values become a sweep config (``single_run_config``) that the sweep's own code
validates, expands and runs in this process into ``--results/--name`` (default
``results/<command>``): the same run id and the same tables as a one-run sweep with the
same values, so ``summary``, ``report``, ``plot`` and ``certify`` work on the folder. The
command prints the sweep's summary of that folder.
"""

from __future__ import annotations

import argparse
import json
import types
import typing
from pathlib import Path
from typing import Any

from pydantic.fields import FieldInfo

from phbench.backend import DTYPES
from phbench.errors import PhbenchError
from phbench.experiments.base import ExperimentKind, get_kind, kind_names
from phbench.report.options import default_text
from phbench.sweep.config import DEFAULT_RESULTS, BackendConfig


def _scalar(annotation: Any) -> Any:
    """The non-None member of ``X | None`` (or ``annotation`` itself)."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        members = [arg for arg in typing.get_args(annotation) if arg is not type(None)]
        if len(members) == 1:
            return members[0]
    return annotation


def _mapping(text: str) -> dict[str, Any]:
    """A ``--perturbation '{"mass": 0.1}'`` value: a JSON object."""
    try:
        value = json.loads(text)
    except ValueError:
        value = None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}")
    return value


def _flag_arguments(field: FieldInfo) -> dict[str, Any]:
    """``add_argument`` keywords for one option: its type, choices and help."""
    annotation = _scalar(field.annotation)
    origin = typing.get_origin(annotation)
    arguments: dict[str, Any] = {"help": f"{field.description} (default {default_text(field)})"}
    if annotation is bool:
        return arguments | {"action": argparse.BooleanOptionalAction}
    if origin is typing.Literal:
        choices = typing.get_args(annotation)
        return arguments | {"choices": choices, "type": type(choices[0])}
    if origin is list:
        (item,) = typing.get_args(annotation)
        return arguments | {"nargs": "+", "type": item, "metavar": item.__name__.upper()}
    if origin is dict:
        return arguments | {"type": _mapping, "metavar": "JSON"}
    return arguments | {"type": annotation}


def add_kind_parser(subparsers: argparse._SubParsersAction, kind: ExperimentKind) -> None:
    """The subcommand ``kind.command``: common arguments, then one flag per option."""
    summary = (kind.doc.strip().splitlines() or [kind.name])[0]
    parser = subparsers.add_parser(
        kind.command,
        help=summary,
        description=f"{summary} One run of the experiment kind {kind.name!r}, stored as a "
        "sweep of one run; the options are the kind's YAML keys (docs/sweep.md).",
    )
    backend = BackendConfig()
    parser.add_argument("system", help="system plugin name (see `phbench list`)")
    fields = kind.options.model_fields
    for name, field in fields.items():
        if field.is_required():
            parser.add_argument(name, help=field.description)
    parser.add_argument(
        "--task", default=None, help="task name (default: the system's default task)"
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a system parameter (repeatable)",
    )
    parser.add_argument("--backend", default=backend.name, help=f"default {backend.name}")
    parser.add_argument("--dtype", default=backend.dtype, choices=DTYPES)
    parser.add_argument("--device", default=backend.device)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--results", type=Path, default=DEFAULT_RESULTS, help="results root")
    parser.add_argument(
        "--name",
        default=kind.command,
        help=f"store folder under --results (default {kind.command})",
    )
    options = parser.add_argument_group(f"options of {kind.name!r}")
    for name, field in fields.items():
        if field.is_required():
            continue
        flags = [f"--{name}"] + ([f"--{name.replace('_', '-')}"] if "_" in name else [])
        options.add_argument(*flags, dest=name, default=None, **_flag_arguments(field))
    parser.set_defaults(run=run_single, experiment_kind=kind.name)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """One subcommand per experiment kind that declares a ``command``."""
    for name in kind_names():
        kind = get_kind(name)
        if kind.command is not None:
            add_kind_parser(subparsers, kind)


def _parameters(pairs: list[str]) -> dict[str, float]:
    values: dict[str, float] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name.strip():
            raise PhbenchError(f"--param expects NAME=VALUE, got {pair!r}")
        try:
            values[name.strip()] = float(text)
        except ValueError:
            raise PhbenchError(f"--param {name}: {text!r} is not a number") from None
    return values


def single_run_config(args: argparse.Namespace) -> dict[str, Any]:
    """The sweep config of one run with the values of ``args`` (options left at their
    default are not written, so the kind's model fills them in as in any sweep)."""
    kind = get_kind(args.experiment_kind)
    options = {
        name: getattr(args, name)
        for name in kind.options.model_fields
        if getattr(args, name, None) is not None
    }
    return {
        "name": args.name,
        "experiment": {"kind": kind.name},
        "base": {
            "system": {"name": args.system, "parameters": _parameters(args.param)},
            "task": args.task,
            "backend": {"name": args.backend, "dtype": args.dtype, "device": args.device},
            "options": options,
        },
        "sweep": {"seeds": [args.seed]},
    }


#: Where a sweep config's error points -> the argument of a single-run command that set it
#: (after the kind's positionals, ``base.options.controller`` -> ``CONTROLLER``).
FLAG_OF_LOCATION: tuple[tuple[str, str], ...] = (
    ("base.system.parameters.", "--param "),
    ("base.system.name", "SYSTEM"),
    ("base.backend.name", "--backend"),
    ("base.backend.", "--"),
    ("base.options.", "--"),
    ("base.task", "--task"),
    ("name", "--name"),
)


def flag_error(error: PhbenchError, source: str, kind: ExperimentKind) -> PhbenchError:
    """``error`` (``SOURCE: base.options.eta: ...``) naming the command's argument instead
    (``SOURCE: --eta: ...``)."""
    text = str(error)
    head = f"{source}: "
    positionals = [
        (f"base.options.{name}", name.upper())
        for name, field in kind.options.model_fields.items()
        if field.is_required()
    ]
    if text.startswith(head):
        for location, flag in [*positionals, *FLAG_OF_LOCATION]:
            if text[len(head) :].startswith(location):
                return PhbenchError(head + flag + text[len(head) + len(location) :])
    return error


def run_single(args: argparse.Namespace) -> int:
    from phbench.results import summary
    from phbench.sweep.config import parse_config
    from phbench.sweep.executors import InProcess
    from phbench.sweep.runner import run_sweep

    source = f"phbench {args.command}"
    try:
        config = parse_config(single_run_config(args), source)
        report = run_sweep(config, source, InProcess(), args.results)
    except PhbenchError as error:
        raise flag_error(error, source, get_kind(args.experiment_kind)) from None
    print(summary(report.folder))
    return 1 if report.counts["failed"] or report.counts["lost"] else 0
