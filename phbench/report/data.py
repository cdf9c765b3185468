"""The tables of a sweep folder and the groups of runs a report compares.

A report groups the runs by spec columns of the ``runs`` table (``--by``). A column may be
named in full (``experiment.options.rho``) or by a short name: ``NAME`` matches the column
``NAME``, ``NAME.name`` (``system`` -> ``system.name``) or the one column ending in
``.NAME`` (``controller`` -> ``experiment.options.controller``). The default is the sweep's
swept columns without ``seed`` (so seeds are pooled), or the controller when nothing was
swept.

``load_results`` reads a folder's tables afresh on every call, except inside a
``shared_loads()`` block, where each folder is read once and the same ``Results`` returned
to every caller until the block ends (``phbench docs`` regenerates dozens of tables from a
dozen folders). Consumers derive new frames and never modify a ``Results`` in place.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from phbench.errors import PhbenchError
from phbench.experiments.base import get_kind
from phbench.sweep.store import Store

CONTROLLER = "experiment.options.controller"
SEED = "seed"


@dataclass(frozen=True)
class Group:
    """Runs that share the values of the grouping columns.

    Attributes:
        values: the grouping columns' values, in the order of ``by``.
        label: a short text for legends and table rows, e.g. ``oes, rho=0.01``.
        run_ids: the group's runs, finished ones of every status.
        controller: the controller plugin of the group, when it has exactly one.
    """

    values: tuple[object, ...]
    label: str
    run_ids: tuple[str, ...]
    controller: str | None


@dataclass
class Results:
    """A sweep folder's tables over its finished runs (``phbench.results.load``).

    Attributes:
        folder: the results folder.
        tables: table name -> DataFrame; ``runs`` has one row per run.
        swept: the swept columns of the sweep (``sweep.json``) present in ``runs``.
    """

    folder: Path
    tables: dict[str, pd.DataFrame]
    swept: list[str]

    @property
    def runs(self) -> pd.DataFrame:
        return self.tables["runs"]

    def table(self, name: str) -> pd.DataFrame | None:
        """The table ``name``, or None when no run wrote it."""
        return self.tables.get(name)

    def row(self, run_id: str) -> pd.Series:
        """The ``runs`` row of one run."""
        return self.runs.set_index("run_id").loc[run_id]

    def on_plants(self, plants: str) -> Results:
        """These results scored on ``plants``: ``run`` (each run's own plant, the
        ``episodes`` table) or ``drawn`` (the plants drawn from the system's distribution,
        ``robust_episodes`` of option ``robust_plants``, in place of ``episodes``)."""
        if plants == "run":
            return self
        if plants != "drawn":
            raise PhbenchError(f"--plants must be run or drawn, got {plants!r}")
        drawn = self.table("robust_episodes")
        if drawn is None:
            raise PhbenchError(
                f"{self.folder}: no run scored its policy over drawn plants (robust_episodes; "
                "option robust_plants)"
            )
        return Results(self.folder, self.tables | {"episodes": drawn}, self.swept)


#: folder -> its Results while a ``shared_loads`` block runs (None outside one)
_SHARED: ContextVar[dict[Path, Results] | None] = ContextVar("shared_loads", default=None)


@contextmanager
def shared_loads() -> Iterator[None]:
    """Within the block, ``load_results`` of one folder (the same path) reads its store once
    and returns that ``Results`` object again on every later call; the memo is dropped when
    the block ends, so a later call reads the store afresh. A nested block shares the
    outer one's memo. Callers must not modify the shared ``Results`` or its tables."""
    if _SHARED.get() is not None:
        yield
        return
    token = _SHARED.set({})
    try:
        yield
    finally:
        _SHARED.reset(token)


def load_results(folder: Path) -> Results:
    """The finished runs of the sweep in ``folder``; an error when there are none. Inside a
    ``shared_loads`` block, read once per folder (see there)."""
    memo = _SHARED.get()
    if memo is None:
        return _read_results(folder)
    key = Path(folder)
    if key not in memo:
        memo[key] = _read_results(key)
    return memo[key]


def _read_results(folder: Path) -> Results:
    """The ``Results`` of ``folder``'s store, read now."""
    store = Store(Path(folder))
    if not store.root.is_dir():
        raise PhbenchError(f"{folder}: no such results folder")
    tables = store.load()
    if "runs" not in tables or tables["runs"].empty:
        raise PhbenchError(f"{folder}: no finished runs")
    manifest = store.manifest() or {}
    tables["runs"] = later_defaults(tables["runs"])
    swept = [column for column in manifest.get("swept", []) if column in tables["runs"]]
    return Results(Path(folder), tables, swept)


def later_defaults(runs: pd.DataFrame) -> pd.DataFrame:
    """``runs`` with the options a run's spec left out at their default (its kind's
    ``LATER_OPTIONS``) filled in with that default, so that a sweep over ``randomize:
    [false, true]`` reads False and True, not NaN and True, and a folder whose runs all
    left out ``model`` still has its column (a scalar default's). A kind not installed here
    keeps its columns as they are."""
    if "experiment.kind" not in runs:
        return runs
    runs = runs.copy()
    for name in runs["experiment.kind"].dropna().unique():
        rows = runs["experiment.kind"] == name
        modules = runs.loc[rows, "experiment.module"] if "experiment.module" in runs else []
        module = next((m for m in modules if isinstance(m, str)), None)
        try:
            options = get_kind(name, module).options
        except PhbenchError:
            continue
        for option in options.LATER_OPTIONS:
            column = f"experiment.options.{option}"
            default = options.model_fields[option].get_default(call_default_factory=True)
            if column not in runs and isinstance(default, str | bool | int | float):
                runs[column] = pd.Series([pd.NA] * len(runs), index=runs.index, dtype=object)
            if column in runs:
                filled = runs[column].astype(object).where(runs[column].notna() | ~rows, default)
                runs[column] = pd.Series(list(filled), index=runs.index).infer_objects()
    return runs


def short_name(column: str) -> str:
    """The short name of a spec column: ``system.name`` -> ``system``, else the last part."""
    parts = column.split(".")
    return parts[-2] if parts[-1] == "name" and len(parts) > 1 else parts[-1]


def resolve_column(runs: pd.DataFrame, name: str) -> str:
    """The ``runs`` column that ``name`` means (see the module); an error names candidates."""
    if name in runs.columns:
        return name
    if f"{name}.name" in runs.columns:
        return f"{name}.name"
    matches = [column for column in runs.columns if column.endswith(f".{name}")]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise PhbenchError(f"--by {name!r} is ambiguous: {', '.join(sorted(matches))}")
    spec = [c for c in runs.columns if c.split(".")[0] in ("system", "experiment", "backend")]
    known = sorted({short_name(column) for column in spec} | {"task", SEED})
    raise PhbenchError(f"--by {name!r}: no such spec column (known: {', '.join(known)})")


def grouping(results: Results, names: list[str] | None) -> list[str]:
    """The full grouping columns of ``--by`` names, or the default (see the module)."""
    if names is not None:
        columns = [resolve_column(results.runs, name) for name in names]
        return list(dict.fromkeys(columns))
    swept = [column for column in results.swept if column != SEED]
    if swept:
        return swept
    return [CONTROLLER] if CONTROLLER in results.runs.columns else []


def value_text(value: object) -> str:
    """A spec value as text: numbers in their shortest form (``0.001``), others as str."""
    if isinstance(value, float | np.floating):
        return f"{float(value):g}"
    return str(value)


def group_label(columns: list[str], values: tuple[object, ...]) -> str:
    """``oes, rho=0.01``: text values bare, numbers as ``name=value``; ``all`` when empty."""
    parts = [
        value_text(value) if isinstance(value, str) else f"{short_name(column)}={value_text(value)}"
        for column, value in zip(columns, values, strict=True)
    ]
    return ", ".join(parts) or "all"


def groups(results: Results, by: list[str]) -> list[Group]:
    """The groups of runs by the columns ``by``, sorted by their values."""
    runs = results.runs
    if not by:
        return [Group((), "all", tuple(runs["run_id"]), _controller(runs))]
    found = []
    for values, frame in runs.groupby(by, sort=True, dropna=False):
        key = values if isinstance(values, tuple) else (values,)
        label = group_label(by, key)
        found.append(Group(key, label, tuple(frame["run_id"]), _controller(frame)))
    return found


def _controller(runs: pd.DataFrame) -> str | None:
    if CONTROLLER not in runs.columns:
        return None
    names = runs[CONTROLLER].dropna().unique()
    return str(names[0]) if len(names) == 1 else None


def representative(results: Results, group: Group, table: str) -> str | None:
    """The run of ``group`` with the lowest seed that has rows in ``table`` (None: none)."""
    frame = results.table(table)
    if frame is None:
        return None
    present = set(frame["run_id"]) & set(group.run_ids)
    if not present:
        return None
    runs = results.runs[results.runs["run_id"].isin(present)]
    order = runs.sort_values([SEED, "run_id"] if SEED in runs else ["run_id"])
    return str(order["run_id"].iloc[0])


def rows_of(results: Results, table: str, run_id: str) -> pd.DataFrame:
    """The rows of ``table`` of one run (empty when the run wrote none)."""
    frame = results.table(table)
    if frame is None:
        return pd.DataFrame()
    return frame[frame["run_id"] == run_id]
