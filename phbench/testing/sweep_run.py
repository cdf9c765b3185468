"""The ``sweep_run`` check: one tiny policy run of a controller on a plant, made as a sweep
makes it.

The run is a one-run ``SweepConfig`` built in memory: the system with its default
parameters on its task ``swingup`` (the sweeps' default) or else its first, the backend in
float64 on the CPU, and the options ``TINY`` (2 optimizer steps of 4 initial states over
0.2 s, 8 test episodes over 0.4 s, 8 hidden units, the certificate on; those the
controller does not read left out, ``read_options``; a gain controller's grid follows the
run's size, 4 x 3 points on 16 states).
``phbench.sweep.runner.run_sweep`` runs it with the in-process executor into a temporary
folder: the config is expanded and its options checked as ``phbench validate`` does, the
controller is trained on the exact plant and evaluated on the true plant, the figure
tables and the stability certificate are computed and the tables stored; then the store's
summary, ``phbench plot`` and ``phbench report`` are made from it. The check fails where a
sweep would: a refused config, a failed or diverged run (with the error and the line that
raised it, but for a wrong shape, whose ``phbench.shapes`` line names the plugin), or an
error of the summary, the report or a figure.

The experiment kind is ``contract_policy``, the ``policy`` kind with the certificate's
sample set thinned to ``COARSE_DOMAIN`` (the same computation on a few hundred states at 2
times instead of tens of thousands at 7), so that a case costs seconds.
"""

from __future__ import annotations

import io
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from phbench._hookspecs import hookimpl
from phbench.errors import PhbenchError
from phbench.experiments.base import (
    ExperimentKind,
    ExperimentResult,
    experiment,
    kind_of,
    read_options,
)
from phbench.experiments.policy import PolicyOptions, run_known_plant
from phbench.results import load, summary
from phbench.shapes import ShapeError
from phbench.sweep.config import SweepConfig, parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep
from phbench.testing.failures import ContractError, raised, raised_in

KIND = "contract_policy"
SOURCE = "the contract kit's sweep config"

#: the ``policy`` options of the run (the controller is added per case)
TINY: dict[str, Any] = {
    "iters": 2,
    "batch": 4,
    "horizon": 0.2,
    "test": 8,
    "eval_horizon": 0.4,
    "record_states": 2,
    "record_horizon": 0.1,
    "saved_trajectories": 2,
    "hidden": 8,
    "certificate": True,
}

#: the certificate's samples (``phbench.certify.DomainSettings``): a 21 x 21 grid for n = 1,
#: 256 Halton points for n >= 2, a 5-point component lattice per axis, t in {0, horizon}
COARSE_DOMAIN: dict[str, int] = {
    "grid_points": 21,
    "quasi_random": 256,
    "lattice_points": 5,
    "times": 2,
}


class ContractPolicyOptions(PolicyOptions):
    """The ``policy`` options, with the certificate computed on ``COARSE_DOMAIN``."""

    def certificate_settings(self) -> Any:
        settings = super().certificate_settings()
        return replace(settings, domain=replace(settings.domain, **COARSE_DOMAIN))


@experiment(KIND, options=ContractPolicyOptions)
def run_contract_policy(spec: dict[str, Any]) -> ExperimentResult:
    """A ``policy`` run whose certificate is computed on ``COARSE_DOMAIN``."""
    return run_known_plant(
        ContractPolicyOptions.model_validate(spec["experiment"]["options"]), spec
    )


def one_run(system: type, controller: str, backend: str) -> SweepConfig:
    """The config of the check's single run."""
    return parse_config(
        {
            "name": "contract",
            "experiment": {"kind": KIND, "module": __name__},
            "base": {
                "system": {"name": system.name},
                "task": system.task_by_default(),
                "backend": {"name": backend, "dtype": "float64", "device": "cpu"},
                "options": read_options(ContractPolicyOptions, TINY | {"controller": controller}),
            },
        },
        SOURCE,
    )


def check_run(folder: Path, label: str) -> None:
    """The stored run is ``ok``; a failed one names its error and where it was raised."""
    tables = load(folder)
    run = tables["runs"].iloc[0]
    if run["status"] == "ok":
        return
    if run["status"] == "diverged":
        raise ContractError(f"the sweep run of {label} diverged: {run['error']}")
    errors = tables.get("errors")
    trace = errors["traceback"].iloc[0] if errors is not None else ""
    at = "" if _shape_error(trace) else raised_in(trace)
    raise ContractError(f"the sweep run of {label} failed: {run['error']}{at}")


def _shape_error(trace: str) -> bool:
    """Whether a stored traceback ends in a ``ShapeError``, whose line names the plugin and
    the shapes (the line it was raised at is phbench's check, not the plugin's code)."""
    lines = trace.strip().splitlines()
    return bool(lines) and lines[-1].startswith(f"{ShapeError.__module__}.{ShapeError.__name__}")


def make_outputs(folder: Path, label: str) -> None:
    """The summary, figures (drafts) and report of the store in ``folder``, made by the code
    of ``phbench summary``, ``plot`` and ``report``; an error names the step."""
    from phbench.report.data import grouping, load_results
    from phbench.report.document import write_report
    from phbench.report.figures import KINDS, plot

    step = "phbench summary"
    try:
        summary(folder)
        results = load_results(folder)
        by = grouping(results, None)
        step = "phbench plot"
        _, _, failed = plot(results, by, list(KINDS), folder / "figures", draft=True)
        step = "phbench report"
        write_report(results, by, ["md", "tex", "csv"], folder / "report", folder / "figures")
    except Exception as error:
        raise ContractError(f"{step} of the sweep run of {label} failed: {raised(error)}") from None
    if failed:
        raise ContractError(f"phbench plot of the sweep run of {label} could not draw {failed[0]}")


def check_sweep_run(system: type, controller: str, backend: str) -> None:
    """The check (see the module) of the plugins ``system`` (its class), ``controller`` and
    ``backend`` (names); raises ``ContractError`` with the reason."""
    label = f"{system.name} with {controller} on {backend}"
    with tempfile.TemporaryDirectory(prefix="phbench-contract-") as temporary:
        config = one_run(system, controller, backend)
        try:
            report = run_sweep(config, SOURCE, InProcess(), Path(temporary), stream=io.StringIO())
        except PhbenchError as error:
            raise ContractError(f"a sweep refuses the run of {label}: {error}") from None
        check_run(report.folder, label)
        make_outputs(report.folder, label)


@hookimpl
def phbench_experiments() -> list[ExperimentKind]:
    """This module's experiment kind (registered when a config names this module)."""
    return [kind_of(run_contract_policy)]
