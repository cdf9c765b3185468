"""The harness every benchmark runs on: its arguments, its notes, its record files.

``benchmark_parser`` builds the parser, ``start`` parses the command line and takes the
machine's provenance, ``Invocation.write`` records ``<out>/<name>[-<tag>]-<date>-<host>.csv``
(the provenance on every row) and ``.md`` (provenance, the notes: the command first, every
``--note`` last; the table). Times are wall-clock seconds of ``time.perf_counter``.
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata
import io
import os
import platform
import re
import resource
import shlex
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Any, NamedTuple

from phbench import default_registry
from phbench.sweep.config import load_config, parse_config
from phbench.sweep.executors import Executor, Finished
from phbench.sweep.expand import expand
from phbench.sweep.locks import Sweep
from phbench.sweep.runner import run_sweep
from phbench.sweep.spec import RunSpec
from phbench.sweep.store import Store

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
    """The provenance columns of a measurement, as text: ``date`` (ISO), ``host``, ``cpu``
    (model), ``cores`` (logical), ``load_1m`` (the 1-minute load average now: it flags runs
    that shared the CPUs), ``python`` and the version of each of ``PACKAGES``."""
    machine = {
        "date": date.today().isoformat(),
        "host": platform.node() or "unknown",
        "cpu": cpu_model(),
        "cores": str(os.cpu_count() or 0),
        "load_1m": f"{os.getloadavg()[0]:.2f}",
        "python": platform.python_version(),
    }
    return machine | {name: package_version(name) for name in PACKAGES}


class Timing(NamedTuple):
    """Wall-clock seconds of repeated calls: how many, their median, least and most."""

    repeats: int
    median: float
    minimum: float
    maximum: float

    @classmethod
    def of(cls, seconds: Sequence[float]) -> Timing:
        """The timing of calls that took ``seconds``."""
        return cls(len(seconds), statistics.median(seconds), min(seconds), max(seconds))


def time_call(call: Callable[[], object]) -> float:
    """Wall-clock seconds of one call (``call`` must block until its work is done)."""
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def time_repeats(call: Callable[[], object], repeats: int, budget_s: float) -> Timing:
    """Time ``repeats`` calls, stopping early once ``budget_s`` seconds are spent, but after
    at least ``min(3, repeats)``: a slow case gets fewer repeats rather than none."""
    floor = min(3, repeats)
    seconds: list[float] = []
    while len(seconds) < repeats and (len(seconds) < floor or sum(seconds) < budget_s):
        seconds.append(time_call(call))
    return Timing.of(seconds)


def start_jax_with_cpu_devices(count: int) -> None:
    """Start JAX with ``count`` CPU devices (before anything else uses it), so that backends
    with ``shards`` up to ``count`` can be made later in the same process."""
    if count > 1:
        import jax

        jax.config.update("jax_num_cpu_devices", count)


def peak_rss_mb() -> float:
    """The peak resident set size of this process so far, in MiB (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def rss_mb(pid: int) -> float:
    """The resident memory of process ``pid`` now (VmRSS), in MiB; 0 when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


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


def markdown_table(columns: Sequence[str], rows: Sequence[Mapping[str, object]]) -> str:
    """A GitHub-flavoured Markdown table of ``columns`` of the rows (cells by ``cell_text``);
    columns after the first are right-aligned."""
    lines = [
        "| " + " | ".join(columns) + " |",
        "|" + "|".join([":---"] + ["---:"] * (len(columns) - 1)) + "|",
    ]
    lines += ["| " + " | ".join(cell_text(row[c]) for c in columns) + " |" for row in rows]
    return "\n".join(lines)


def machine_summary(machine: Mapping[str, str]) -> str:
    """A Markdown bullet list of the provenance: machine, Python and library versions."""
    libraries = ", ".join(f"{name} {machine[name]}" for name in PACKAGES)
    return (
        f"- date: {machine['date']}\n- host: {machine['host']}, CPU: {machine['cpu']}, "
        f"{machine['cores']} cores, 1-minute load average at start {machine['load_1m']}\n"
        f"- Python {machine['python']}; {libraries}"
    )


def write_record(
    path_stem: Path,
    title: str,
    machine: Mapping[str, str],
    rows: Sequence[Mapping[str, object]],
    columns: Sequence[str],
    notes: str,
) -> str:
    """``<path_stem>.csv`` (the provenance on every row) and ``<path_stem>.md`` (``# title``,
    provenance, ``notes``, the table of ``columns``); returns the Markdown table."""
    csv_path, md_path = (path_stem.with_name(f"{path_stem.name}{end}") for end in (".csv", ".md"))
    write_csv(csv_path, [dict(machine) | dict(row) for row in rows])
    table = markdown_table(columns, rows)
    md_path.write_text("\n\n".join([f"# {title}", machine_summary(machine), notes, table]) + "\n")
    return table


def benchmark_parser(
    module: str, description: str | None = None, *, threads: Sequence[int] | None = None,
    run: bool = False,
) -> argparse.ArgumentParser:  # fmt: skip
    """The arguments every benchmark takes: ``--out DIR``, ``--tag NAME`` (added to the file
    names) and ``--note TEXT`` (repeatable: a line of the notes); ``threads`` (the default
    counts) adds ``--threads N ...``, the torch thread counts, one row per count; ``run`` adds
    ``CONFIG --where COLUMN=VALUE ...``, which select one run of a sweep config
    (``selected_run``)."""
    parser = argparse.ArgumentParser(prog=f"python -m {module}", description=description)
    if run:
        parser.add_argument("config", type=Path, help="a sweep config")
        parser.add_argument(
            "--where", nargs="*", default=[], metavar="COLUMN=VALUE",
            help="swept values (full or short column names) that select one run",
        )  # fmt: skip
    if threads is not None:
        parser.add_argument(
            "--threads", nargs="+", type=int, default=list(threads), help="torch thread counts"
        )
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--tag", default="", help="added to the result file names")
    parser.add_argument("--note", action="append", default=[], help="a line of the notes")
    return parser


def where_values(where: Sequence[str]) -> dict[str, str]:
    """``COLUMN=VALUE`` items as a mapping; a malformed item is a one-line error."""
    if bad := [item for item in where if "=" not in item]:
        raise SystemExit(f"error: --where {bad[0]!r}: expected COLUMN=VALUE")
    return dict(item.split("=", 1) for item in where)


def run_matches(run: RunSpec, where: Mapping[str, str]) -> bool:
    """Whether the run's swept values (full or short column names) equal ``where``'s."""
    for key, wanted in where.items():
        columns = [column for column in run.swept if column == key or column.endswith(f".{key}")]
        if not columns or any(str(run.swept[column]) != wanted for column in columns):
            return False
    return True


def selected_run(config_path: Path, where: Sequence[str]) -> RunSpec:
    """The one run of the config whose swept values match every ``COLUMN=VALUE`` item."""
    wanted = where_values(where)
    runs = [
        run for run in expand(load_config(config_path), str(config_path))
        if run_matches(run, wanted)
    ]  # fmt: skip
    if len(runs) != 1:
        raise SystemExit(f"error: --where selects {len(runs)} runs of {config_path}, not 1")
    return runs[0]


@dataclass
class Invocation:
    """One benchmark run: its module, its command-line arguments, what they parse to, and the
    provenance of the machine taken at its start."""

    module: str
    argv: list[str]
    args: argparse.Namespace
    machine: dict[str, str] = field(default_factory=provenance)

    def notes(self, *lines: str) -> str:
        """The record's notes: the command that made it, ``lines`` and every ``--note``, one
        bullet each."""
        command = shlex.join(["python", "-m", self.module, *self.argv])
        bullets = [f"command: `{command}`", *lines, *self.args.note]
        return "\n".join(f"- {line}" for line in bullets)

    def stem(self, name: str) -> Path:
        """``<out>/[<name>-][<tag>-]<date>-<host>`` (no suffix), the host reduced to
        filename-safe characters."""
        host = re.sub(r"[^A-Za-z0-9._-]+", "_", self.machine["host"]) or "unknown"
        parts = (name, self.args.tag, self.machine["date"], host)
        return self.args.out / "-".join(part for part in parts if part)

    def write(
        self, name: str, title: str, rows: Sequence[Mapping[str, Any]], columns: Sequence[str],
        *lines: str,
    ) -> None:  # fmt: skip
        """The record ``<stem>.csv`` and ``.md`` with the notes of ``lines``; prints its
        Markdown table."""
        notes = self.notes(*lines)
        print(write_record(self.stem(name), title, self.machine, rows, columns, notes))


def start(parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> Invocation:
    """Parse ``argv`` (default ``sys.argv[1:]``) and take the machine's provenance."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    module = parser.prog.removeprefix("python -m ")
    return Invocation(module, arguments, parser.parse_args(arguments))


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


def run_named(config_path: Path, where: Sequence[str], run: RunSpec) -> str:
    """How a record's notes name the run ``selected_run`` chose: its id, config and items."""
    return f"run {run.run_id} of `{config_path}` ({' '.join(where) or 'the only run'})"


def phbench_command(*arguments: str) -> list[str]:
    """The command line ``phbench ARGUMENTS`` in a new process of this interpreter (its
    environment's phbench, whatever PATH holds)."""
    return [sys.executable, "-m", "phbench.cli.main", *arguments]


#: The notes' line on ``library_cases``'s shards.
SHARDS_NOTE = (
    "jax rows with `shards` N split each step's batch over N CPU devices (one thread each, "
    "gradients averaged)."
)


def library_cases(
    library: str, shards: Sequence[int], threads: Sequence[int]
) -> list[tuple[int, int | str]]:
    """(shards, torch threads) of each case on ``library``: jax one per count of ``shards``
    (CPU devices a step's batch is split over), torch one per count of ``threads`` (its
    intra-op threads); a count that does not apply is 1 shard and no thread count (``""``,
    as the record shows it)."""
    return [
        (count, thread)
        for count in (shards if library == "jax" else [1])
        for thread in (threads if library == "torch" else [""])
    ]


def use_torch_threads(threads: int | str) -> None:
    """Set torch's intra-op thread count for a case of ``library_cases`` (``""``: left)."""
    if threads != "":
        import torch

        torch.set_num_threads(int(threads))


def make_backend(name: str, dtype: str, shards: int = 1) -> Any:
    """The registry's backend ``name`` in ``dtype``; jax's splits each step's batch over
    ``shards`` CPU devices (``start_jax_with_cpu_devices`` first)."""
    options = {"shards": shards} if name == "jax" else {}
    return default_registry().backend(name, dtype=dtype, **options)


@dataclass(frozen=True)
class TimedSweep:
    """What ``timed_sweep`` saw: the runs by how they ended (``"ok"``, ...), the tables read
    back by name, the ``time.perf_counter`` seconds at the start and the wall seconds."""

    counts: dict[str, int]
    tables: dict[str, Any]
    started: float
    seconds: float


def timed_sweep(
    data: dict[str, Any], executor: Executor, tables: Sequence[str] | None = ()
) -> TimedSweep:
    """A sweep of the config ``data`` into an empty temporary folder (its output discarded),
    timed from its start to its end; ``tables``: the stored tables read back (None: all)."""
    source = f"{data['name']}.yaml"
    config = parse_config(data, source)
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        report = run_sweep(config, source, executor, Path(folder), stream=io.StringIO())
        seconds = time.perf_counter() - started
        loaded = Store(report.folder).read(tables).tables if tables is None or tables else {}
    return TimedSweep(report.counts, loaded, started, seconds)


#: JAX's duration events of an XLA compilation and of a trace, by the end of their names.
JAX_EVENTS = {"compile": "backend_compile_duration", "trace": "jaxpr_trace_duration"}


def jax_event_seconds() -> dict[str, list[float]]:
    """From this call on, the seconds of every XLA compilation and every trace of this
    process, appended to the lists under ``"compile"`` and ``"trace"`` (a listener of
    ``jax.monitoring``)."""
    import jax

    seconds: dict[str, list[float]] = {name: [] for name in JAX_EVENTS}

    def heard(event: str, duration: float, **_: Any) -> None:
        for name, suffix in JAX_EVENTS.items():
            if event.endswith(suffix):
                seconds[name].append(duration)

    jax.monitoring.register_event_duration_secs_listener(heard)
    return seconds
