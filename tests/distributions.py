"""Throwaway plugin distributions for tests (importable as ``distributions`` with tests/ on
the path): a folder of modules plus a dist-info whose entry points register them, and the
``phbench`` command run with that folder on PYTHONPATH."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path


def install_distribution(
    site: Path,
    name: str,
    version: str,
    modules: dict[str, str],
    entry_points: dict[str, str] | None = None,
) -> None:
    """Install a throwaway distribution into ``site``: its modules and a dist-info folder
    whose entry_points.txt lists ``entry_points`` (name -> object reference) in the
    ``phbench`` group, by default each module under its own name."""
    for module, source in modules.items():
        (site / f"{module}.py").write_text(textwrap.dedent(source))
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    listed = entry_points or {module: module for module in modules}
    lines = "\n".join(f"{entry} = {target}" for entry, target in listed.items())
    (info / "entry_points.txt").write_text(f"[phbench]\n{lines}\n")
    records = [f"{module}.py,," for module in modules] + [f"{info.name}/METADATA,,"]
    (info / "RECORD").write_text("\n".join(records) + "\n")


def run_phbench(
    site: Path | None, *args: str, env: dict[str, str] | None = None, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """``python -m phbench.cli.main ARGS`` with ``site`` (if any) on PYTHONPATH."""
    extra = {} if site is None else {"PYTHONPATH": str(site)}
    return subprocess.run(
        [sys.executable, "-m", "phbench.cli.main", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **extra, **(env or {})},
        timeout=timeout,
    )
