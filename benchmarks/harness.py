"""Helpers every benchmark shares: provenance of a measurement, timing, CSV and Markdown.

Each benchmark row starts with the provenance columns of ``provenance()``: the date, the
machine (host name, CPU model, logical core count) and the versions of Python and of the
libraries a timing depends on. ``time_repeats`` measures wall-clock seconds of a call with
``time.perf_counter``; ``write_csv`` and ``write_markdown`` record the results.
"""

from __future__ import annotations

import csv
import importlib.metadata
import os
import platform
import re
import resource
import statistics
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import date
from pathlib import Path

from phbench.sweep.executors import Executor, Finished
from phbench.sweep.locks import Sweep
from phbench.sweep.spec import RunSpec

#: Distributions whose versions are recorded with every measurement.
PACKAGES: tuple[str, ...] = ("phbench", "numpy", "torch", "torchdiffeq", "jax", "jaxlib", "diffrax")


def cpu_model() -> str:
    """The CPU model name: from /proc/cpuinfo on Linux, else ``platform.processor()``."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def package_version(name: str) -> str:
    """The installed version of a distribution, or ``not installed``."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def provenance() -> dict[str, str]:
    """The provenance columns of a measurement, as text.

    Keys: ``date`` (ISO), ``host``, ``cpu`` (model), ``cores`` (logical), ``load_1m`` (the
    1-minute load average when this is called, which flags runs that shared the CPUs with
    other work), ``python`` and the version of each of ``PACKAGES``.
    """
    machine = {
        "date": date.today().isoformat(),
        "host": platform.node() or "unknown",
        "cpu": cpu_model(),
        "cores": str(os.cpu_count() or 0),
        "load_1m": f"{os.getloadavg()[0]:.2f}",
        "python": platform.python_version(),
    }
    return machine | {name: package_version(name) for name in PACKAGES}


@dataclass(frozen=True)
class Timing:
    """Wall-clock seconds of repeated calls."""

    seconds: tuple[float, ...]

    @property
    def repeats(self) -> int:
        return len(self.seconds)

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)

    @property
    def minimum(self) -> float:
        return min(self.seconds)

    @property
    def maximum(self) -> float:
        return max(self.seconds)


def time_call(call: Callable[[], object]) -> float:
    """Wall-clock seconds of one call (``call`` must block until its work is done)."""
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def time_repeats(
    call: Callable[[], object], repeats: int, budget_s: float, min_repeats: int = 3
) -> Timing:
    """Time ``repeats`` calls, stopping early once ``budget_s`` seconds are spent.

    At least ``min(min_repeats, repeats)`` calls are timed whatever the budget, so a slow
    case gets fewer repeats rather than none; ``Timing.repeats`` says how many ran.
    """
    floor = min(min_repeats, repeats)
    seconds: list[float] = []
    while len(seconds) < repeats and (len(seconds) < floor or sum(seconds) < budget_s):
        seconds.append(time_call(call))
    return Timing(tuple(seconds))


def start_jax_with_cpu_devices(count: int) -> None:
    """Start JAX with ``count`` CPU devices (before anything else uses it), so that backends
    with ``shards`` up to ``count`` can be made later in the same process."""
    if count > 1:
        import jax

        jax.config.update("jax_num_cpu_devices", count)


def peak_rss_mb() -> float:
    """The peak resident set size of this process so far, in MiB (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def result_stem(benchmark: str, day: str, host: str) -> str:
    """``<benchmark>-<YYYY-MM-DD>-<host>``, the host reduced to filename-safe characters."""
    safe_host = re.sub(r"[^A-Za-z0-9._-]+", "_", host) or "unknown"
    return f"{benchmark}-{day}-{safe_host}"


def write_csv(path: Path, rows: Sequence[Mapping[str, object]]) -> None:
    """One CSV row per mapping; the columns are every key in order of first appearance
    (a row without a column leaves it empty)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)


def cell_text(value: object) -> str:
    """A table cell: floats to 4 significant digits, anything else as text."""
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table; columns after the first are right-aligned."""
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join([":---"] + ["---:"] * (len(header) - 1)) + "|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def machine_summary(machine: Mapping[str, str]) -> str:
    """A Markdown bullet list of the provenance: machine, Python and library versions."""
    libraries = ", ".join(f"{name} {machine[name]}" for name in PACKAGES)
    return "\n".join(
        [
            f"- date: {machine['date']}",
            f"- host: {machine['host']}, CPU: {machine['cpu']}, {machine['cores']} cores, "
            f"1-minute load average at start {machine['load_1m']}",
            f"- Python {machine['python']}; {libraries}",
        ]
    )


def write_markdown(path: Path, title: str, sections: Sequence[str]) -> None:
    """A Markdown file: ``# title`` then the sections, separated by blank lines."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n\n".join([f"# {title}", *sections]) + "\n")


def write_results(
    out: Path,
    benchmark: str,
    machine: Mapping[str, str],
    rows: Sequence[Mapping[str, object]],
    columns: Sequence[str],
    title: str,
    notes: str,
) -> str:
    """``<out>/<benchmark>-<date>-<host>.csv`` (the provenance on every row) and ``.md``
    (provenance, ``notes``, the table of ``columns``); returns the Markdown table."""
    stem = result_stem(benchmark, machine["date"], machine["host"])
    write_csv(out / f"{stem}.csv", [dict(machine) | dict(row) for row in rows])
    table = markdown_table(columns, [[cell_text(row[c]) for c in columns] for row in rows])
    write_markdown(out / f"{stem}.md", title, [machine_summary(machine), notes, table])
    return table


class Timestamped:
    """A sweep executor that records when each finished run reaches the caller
    (``finished_at``, ``time.perf_counter`` seconds) and then calls ``after_each()``."""

    def __init__(self, executor: Executor, after_each: Callable[[], None] | None = None) -> None:
        self.executor = executor
        self.description = executor.description
        self.after_each = after_each
        self.finished_at: list[float] = []

    def __enter__(self) -> Timestamped:
        self.executor.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.executor.__exit__(*exc)

    def run(self, runs: Iterable[RunSpec], sweep: Sweep | None = None) -> Iterator[Finished]:
        for finished in self.executor.run(runs, sweep):
            self.finished_at.append(time.perf_counter())
            if self.after_each is not None:
                self.after_each()
            yield finished
