"""Running a benchmark from the tests: ``python -m module arguments`` in a child interpreter
(its thread settings and JAX flags stay out of the test process), from the repository root."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_module(module: str, *arguments: str) -> None:
    """``python -m module arguments`` from the repository root; it must exit 0."""
    command = [sys.executable, "-m", module, *arguments]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
