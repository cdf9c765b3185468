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


def installed_skeleton(tmp_path: Path, name: str, kind: str, selection: str) -> tuple[Path, str]:
    """``phbench new-plugin NAME --kind KIND`` into ``tmp_path``, pip-installed into
    ``tmp_path / "site"``, then its own pytest run (the tests matching ``selection``, with
    the kit's cases collected through the package's one conftest line); asserts that it
    passes and returns (site, the pytest output)."""
    result = run_phbench(None, "new-plugin", name, "--kind", kind, "--dir", str(tmp_path))
    assert result.returncode == 0, result.stderr
    package = tmp_path / f"phbench-{name.replace('_', '-')}"
    assert (package / "tests" / "conftest.py").read_text().count("phbench.testing.plugin") == 1
    site = tmp_path / "site"
    pip = ("pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--target")
    subprocess.run(
        [sys.executable, "-m", *pip, str(site), str(package)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    tests = subprocess.run(
        [sys.executable, "-m", "pytest", "-v", "-p", "no:cacheprovider", "-k", selection],
        cwd=package,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(site)},
        timeout=600,
    )
    assert tests.returncode == 0, tests.stdout[-3000:]
    return site, tests.stdout
