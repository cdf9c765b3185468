"""Where and with what a run ran: versions, git state, host, start time."""

from __future__ import annotations

import datetime
import importlib.metadata as metadata
import os
import platform
import socket
import subprocess
from functools import cache
from pathlib import Path

from phbench import __version__

_SOURCE = Path(__file__).resolve().parents[2]


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return ""


def _git(*args: str) -> str | None:
    """Output of a read-only git command in phbench's source tree, or None."""
    try:
        done = subprocess.run(
            ["git", "-C", str(_SOURCE), *args],
            capture_output=True,
            text=True,
            timeout=10,
            env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@cache
def process_provenance() -> dict[str, str | bool]:
    """The same for every run of this process (computed once)."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {
        "provenance.phbench": __version__,
        "provenance.python": platform.python_version(),
        "provenance.torch": _version("torch"),
        "provenance.jax": _version("jax"),
        "provenance.git_commit": commit or "",
        "provenance.git_dirty": bool(status),
        "provenance.host": socket.gethostname(),
    }


def now() -> str:
    """The current time, ISO 8601 in UTC."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds")
