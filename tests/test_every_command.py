"""Every reading command on every kind of sweep: ``summary``, ``report``, ``plot`` and
``certify`` on tiny ``simulate``, ``fit``, ``policy`` and ``colearn`` stores, on one whose
runs partly failed or diverged, and on an empty one (a sweep recorded, no run finished).

Each command produces its output, saying in one line why a part does not apply (a figure
kind skipped, a run without a certificate), and exits 0; on the empty store ``summary``
says so and exits 0, the others say so in one line and exit 2 (docs/reports.md).
"""

from __future__ import annotations

import re
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
from cli_runner import run_cli
from tiny_stores import CONFIGS, build

from phbench.certify import CertifySettings
from phbench.experiments.policy import PolicyOptions

COMMANDS = ("summary", "report", "plot", "certify")
#: what a command prints to stderr besides warnings: certify's line per run as it goes
PROGRESS = {"certify": re.compile(r"\[\d+/\d+\] run \w+: ")}
#: the certificate's samples (``phbench.certify.DomainSettings``) of these runs: its numbers
#: are tested in test_certify.py, here only the commands that show it
COARSE_DOMAIN = {"grid_points": 21, "quasi_random": 256, "lattice_points": 5, "times": 2}


def coarse_certificate(options: PolicyOptions) -> CertifySettings:
    """The run's certificate settings on ``COARSE_DOMAIN``."""
    settings = CERTIFICATE_SETTINGS(options)
    return replace(settings, domain=replace(settings.domain, **COARSE_DOMAIN))


CERTIFICATE_SETTINGS = PolicyOptions.certificate_settings


@pytest.fixture(scope="module")
def stores(
    tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest
) -> dict[str, Path]:
    """Every kind's store, the mixed one and an empty one (the simulate sweep's record)."""
    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.setattr(PolicyOptions, "certificate_settings", coarse_certificate)
    request.addfinalizer(monkeypatch.undo)
    root = tmp_path_factory.mktemp("stores")
    built = {name: build(name, root) for name in CONFIGS}
    empty = root / "empty"
    empty.mkdir()
    shutil.copy(built["simulate"] / "sweep.json", empty / "sweep.json")
    return built | {"empty": empty}


def is_notice(command: str, line: str) -> bool:
    """Whether a line of ``command``'s stderr is a warning or its ``PROGRESS``."""
    progress = PROGRESS.get(command)
    return line.startswith("warning: ") or bool(progress and progress.match(line))


def run_ids(folder: Path) -> list[str]:
    """The runs of a store that have a folder."""
    return sorted(path.name for path in (folder / "runs").glob("*"))


def check_output(command: str, folder: Path, out: str) -> None:
    """What ``command`` printed and wrote on a store with finished runs."""
    lines = out.splitlines()
    if command == "summary":
        assert f"in {folder}: ok " in lines[-1]
    elif command == "report":
        assert lines[0].startswith("| ") and (folder / "report" / "report.md").is_file()
    elif command == "plot":
        assert all(line.startswith(("wrote ", "skipped ")) for line in lines), out
        assert (folder / "figures" / "figures.json").is_file()
    else:  # certify: a table of the certified runs, one line for each run without one
        uncertified = [line for line in lines if ": no certificate (" in line]
        assert all(run_id in out for run_id in run_ids(folder))
        assert len(uncertified) == len(run_ids(folder)) or lines[0].startswith("run_id ")


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("store", [*CONFIGS, "empty"])
def test_every_command_on_every_kind_of_store(
    stores: dict[str, Path], store: str, command: str
) -> None:
    folder = stores[store]
    result = run_cli(command, str(folder))
    status, out, err = result.returncode, result.stdout, result.stderr
    assert all(is_notice(command, line) for line in err.splitlines()[:-1]), err
    if store == "empty" and command != "summary":
        assert (status, err) == (2, f"error: {folder}: no finished runs\n")
        return
    assert status == 0, err
    if store == "empty":
        assert out == f"{folder}: no finished runs of 2\n"
        return
    assert all(is_notice(command, line) for line in err.splitlines()), err
    check_output(command, folder, out)
