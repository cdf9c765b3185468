"""The ``phbench`` command run in this process (importable as ``cli_runner`` with tests/ on
the path): ``run_cli("list")`` is ``phbench list`` without the 1-7 s a fresh interpreter
pays to import torch and jax.

Use ``run_cli`` for a test about what a command does: its exit status, what it prints, the
files it writes, its one-line errors, its ``--help`` and argparse usage errors (exit 2).

Keep a real subprocess (``subprocess.run([sys.executable, "-m", "phbench.cli.main", ...])``,
``distributions.run_phbench``) for a test about the process itself: the exit status of a
real interpreter, a process that is killed or signalled, the installed console script
itself, or a command that must not leave state in the test process (process-wide caches).
A throwaway distribution installed in a site folder (``distributions.install_distribution``)
is found in process with ``site=``: the folder is put first on ``sys.path`` while the command
runs, and the modules imported from it are forgotten afterwards.

What differs from a fresh process: the registry (``phbench.registry.default_registry``) is
the test process's own, reloaded only when ``env`` changes the plugin-loading variables;
the registry warns once per process for a given message, so a plugin problem already
reported in this process is not reported again; an exception that ``main()`` does not turn
into an exit status propagates to the test (a process would print a traceback and exit 1).
"""

from __future__ import annotations

import importlib
import os
import sys
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from dataclasses import dataclass
from io import StringIO
from pathlib import Path
from typing import TextIO

from phbench.cli.main import main
from phbench.registry import DISABLE_AUTOLOAD_ENV, ONLY_PLUGINS_ENV, default_registry

#: The variables that decide which plugins ``default_registry()`` loads.
PLUGIN_ENV = (DISABLE_AUTOLOAD_ENV, ONLY_PLUGINS_ENV)
#: The warning categories a fresh interpreter ignores by default (the others it shows once
#: per place they are raised from).
IGNORED_BY_DEFAULT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


@dataclass(frozen=True)
class CliResult:
    """What a command left, under the names of ``subprocess.CompletedProcess``."""

    returncode: int
    stdout: str
    stderr: str


def run_cli(
    *args: str,
    env: Mapping[str, str] | None = None,
    cwd: Path | str | None = None,
    site: Path | None = None,
) -> CliResult:
    """``phbench ARGS`` in this process: ``main(list(args))`` with its output and its
    warnings captured, ``env`` set on top of ``os.environ``, ``cwd`` the working folder and
    ``site`` (a folder of installed distributions) first on ``sys.path`` while it runs (all
    restored afterwards, whatever the command changed)."""
    stdout, stderr = StringIO(), StringIO()
    with (
        _site_folder(site),
        _environment(env or {}),
        _working_folder(cwd),
        _warnings_printed(),
        redirect_stdout(stdout),
        redirect_stderr(stderr),
    ):
        returncode = _exit_status(args)
    return CliResult(returncode, stdout.getvalue(), stderr.getvalue())


def _exit_status(args: tuple[str, ...]) -> int:
    """``main``'s return value, or the status of the ``SystemExit`` that argparse raises
    (``--help``, ``--version``: 0; a usage error: 2)."""
    try:
        return main(list(args))
    except SystemExit as exit_:
        return 0 if exit_.code is None else int(exit_.code)


@contextmanager
def _environment(extra: Mapping[str, str]) -> Iterator[None]:
    """``os.environ`` with ``extra`` set, restored afterwards; the default registry is
    reloaded when the plugin-loading variables change (and again when they are restored)."""
    saved = dict(os.environ)
    os.environ.update(extra)
    plugins_changed = any(os.environ.get(name) != saved.get(name) for name in PLUGIN_ENV)
    if plugins_changed:
        default_registry.cache_clear()
    try:
        yield
    finally:
        _restore_environment(saved)
        if plugins_changed:
            default_registry.cache_clear()


def _restore_environment(saved: Mapping[str, str]) -> None:
    """Put ``os.environ`` back to ``saved``: remove what was added, reset what changed."""
    for name in set(os.environ) - set(saved):
        del os.environ[name]
    for name, value in saved.items():
        if os.environ.get(name) != value:
            os.environ[name] = value


@contextmanager
def _site_folder(site: Path | None) -> Iterator[None]:
    """``site`` first on ``sys.path`` (its entry points found by a fresh default registry);
    afterwards the path, the modules imported from ``site`` and the registry as before."""
    if site is None:
        yield
        return
    folder = str(Path(site).resolve())
    sys.path.insert(0, folder)
    importlib.invalidate_caches()
    default_registry.cache_clear()
    try:
        yield
    finally:
        sys.path.remove(folder)
        for name, module in list(sys.modules.items()):
            if str(getattr(module, "__file__", None) or "").startswith(folder + os.sep):
                del sys.modules[name]
        importlib.invalidate_caches()
        default_registry.cache_clear()


@contextmanager
def _working_folder(cwd: Path | str | None) -> Iterator[None]:
    """The working folder ``cwd`` (if given), the previous one restored afterwards."""
    previous = os.getcwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        yield
    finally:
        os.chdir(previous)


@contextmanager
def _warnings_printed() -> Iterator[None]:
    """Warnings written to ``sys.stderr`` (the captured one) as in a fresh interpreter,
    formatted by ``warnings.formatwarning`` (which ``main()`` sets), instead of recorded by
    pytest; the filters, the printer and the formatter restored afterwards."""
    formatter = warnings.formatwarning
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        for category in IGNORED_BY_DEFAULT:
            warnings.simplefilter("ignore", category)
        warnings.showwarning = _print_warning
        try:
            yield
        finally:
            warnings.formatwarning = formatter


def _print_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """``warnings.showwarning`` writing to the current ``sys.stderr``."""
    (file or sys.stderr).write(warnings.formatwarning(message, category, filename, lineno, line))
