"""The results page of ``phbench report FOLDER --html DIR``: ``DIR/index.html``.

One self-contained page (``phbench.report.html_page``) with what ``report.md`` holds, from
the same functions and so the same numbers: the comparison table
(``phbench.report.tables.table_cells``, its best values in bold; for runs that evaluate no
controller the summary metrics of ``phbench.report.metrics.metric_cells``) with its caption
and definitions, the paired comparison of ``--compare`` (``compare.comparison_cells``), the
stability certificates (``certificate_section.certificate_summary``) and the figures that
``report.md`` embeds (``document.figure_entries``), inline. Then a drill-down per group of
``--by``: its runs, one row per training seed with its status, the error of a failed run
and the run's own summary metrics (the ``metric.*`` columns of the ``runs`` table); and the
provenance of every run: run id, seed, status, start time, wall time (s) and the
``provenance.*`` columns (phbench and library versions, git commit, host).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from phbench.report.bootstrap import RESAMPLES
from phbench.report.certificate_section import EXPLANATION, cell_text, certificate_summary
from phbench.report.compare import CompareSpec, comparison, comparison_cells, comparison_note
from phbench.report.data import SEED, Group, Results, groups, short_name
from phbench.report.document import definitions, figure_entries
from phbench.report.html_page import Figure, Page, Section, Table, write_page
from phbench.report.metrics import METRICS_NOTE, PREFIX, metric_cells, metric_names, metrics_table
from phbench.report.tables import caption, comparison_table, evaluated, table_cells

#: marks a best cell in the text of ``table_cells`` (a private-use character, never data)
STRONG = "\ue000"
STATUSES = ("ok", "failed", "diverged")
PROVENANCE = "provenance."
RUN_COLUMNS = ("run_id", SEED, "status", "started_at", "wall_time_s")


def marked_table(
    caption_text: str,
    header: list[str],
    rows: list[list[str]],
    note: str,
    key_columns: int,
    right: range,
) -> Table:
    """A table of text cells, the columns at ``right`` right-aligned (those of numbers);
    the cells that start with ``STRONG`` are set in bold."""
    strong = frozenset(
        (row, column)
        for row, cells in enumerate(rows)
        for column, cell in enumerate(cells)
        if cell.startswith(STRONG)
    )
    plain = [[cell.removeprefix(STRONG) for cell in cells] for cells in rows]
    frame = pd.DataFrame(plain, columns=header)
    return Table(caption_text, frame, note, key_columns, frozenset(right), strong)


def grouped_text(by: list[str]) -> str:
    """``grouped by eta, controller`` (the columns' short names); ``in one group``."""
    if not by:
        return "in one group"
    return "grouped by " + ", ".join(short_name(column) for column in by)


def status_text(status: pd.Series) -> str:
    """``ok 4, failed 1, diverged 0``: the runs by status."""
    counts = status.value_counts()
    return ", ".join(f"{name} {counts.get(name, 0)}" for name in STATUSES)


def groups_section(results: Results, by: list[str], resamples: int, seed: int) -> Section:
    """The comparison table of ``report.md`` (or the summary metrics of runs that evaluate
    no controller), with its caption and the definitions behind its cells."""
    options = {"resamples": resamples, "seed": seed}
    title = "Runs " + grouped_text(by)
    if evaluated(results):
        table = comparison_table(results, by, **options)
        header, rows = table_cells(table, by, lambda cell: STRONG + cell, latex=False)
        note = caption(table) + "\n\n" + definitions(results, resamples, seed)
    else:
        names = metric_names(results)
        table = metrics_table(results, by, **options)
        header, rows = metric_cells(table, by, names)
        note = METRICS_NOTE
    table = marked_table(title, header, rows, note, len(by), range(len(by), len(header)))
    return Section("Comparison", tables=[table])


def compare_section(
    results: Results, by: list[str], spec: CompareSpec, resamples: int, seed: int
) -> Section:
    """The paired comparison of ``--compare``: one row per group and metric."""
    pairs = comparison(results, by, spec, resamples=resamples, seed=seed)
    header, rows = comparison_cells(pairs, by, spec)
    keys = sum(column in pairs.columns for column in by) + 1  # the groups, the metric
    title = f"{spec.a} against {spec.b} ({short_name(spec.column)}), paired by seed"
    numbers = range(keys, keys + 6)  # seeds, A, B, A - B, A / B, P(A better)
    table = marked_table(title, header, rows, comparison_note(pairs, spec), keys, numbers)
    return Section("Paired comparison", tables=[table])


def certificate_page_section(results: Results, by: list[str]) -> Section | None:
    """The runs' stability certificates, one row per run; None when no run has one."""
    summary = certificate_summary(results, by)
    if summary is None:
        return None
    header = ["group", "run", *summary.columns[1:]]
    rows = [
        [str(row["group"]), str(run_id), *(cell_text(row[c]) for c in summary.columns[1:])]
        for run_id, row in summary.iterrows()
    ]
    numbers = frozenset(range(2, len(header) - 1))  # all but group, run and the note
    table = Table("Per run", pd.DataFrame(rows, columns=header), key_columns=2, right=numbers)
    return Section("Stability certificates", intro=EXPLANATION, tables=[table])


def figures_section(results: Results, figures: Path) -> Section:
    """The figures ``report.md`` embeds (``figures.json`` of ``figures``), inline."""
    entries = figure_entries(figures)
    if not entries:
        return Section("Figures", intro=f"No figures yet: run `phbench plot {results.folder}`.")
    drawn = [
        Figure(entry["caption"], (figures / entry["png"]).read_bytes(), entry["title"])
        for entry in entries
    ]
    return Section("Figures", figures=drawn)


def run_rows(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per run, by training seed: seed, run id, status, the error when a run has
    one, and the summary metrics (``metric.NAME`` as ``NAME``) that any of them recorded."""
    order = [SEED, "run_id"] if SEED in runs else ["run_id"]
    runs = runs.sort_values(order, kind="stable")
    columns = [column for column in (SEED, "run_id", "status") if column in runs]
    if "error" in runs and runs["error"].fillna("").astype(str).str.strip().astype(bool).any():
        columns.append("error")
    metrics = [c for c in runs.columns if c.startswith(PREFIX) and runs[c].notna().any()]
    frame = runs[columns + metrics].reset_index(drop=True)
    return frame.rename(columns={column: column.removeprefix(PREFIX) for column in metrics})


def group_detail(results: Results, group: Group) -> Section:
    """One group's drill-down: its runs (``run_rows``)."""
    runs = results.runs[results.runs["run_id"].isin(group.run_ids)]
    count = f"{len(runs)} run" + ("" if len(runs) == 1 else "s")
    title = f"{group.label}: {count} ({status_text(runs['status'])})"
    return Section(title, tables=[Table("", run_rows(runs), key_columns=1)])


def runs_section(results: Results, by: list[str]) -> Section:
    """The drill-down of every group of ``by``."""
    intro = (
        "Each group's runs, one row per training seed: its status, the error of a failed "
        "run, and the run's own summary metrics (the `metric.*` columns of the runs table). "
        "Open a group to see them."
    )
    details = [group_detail(results, group) for group in groups(results, by)]
    return Section("Runs by group", intro=intro, details=details)


def provenance(results: Results) -> pd.DataFrame:
    """One row per run, in the order they started: ``RUN_COLUMNS`` and the
    ``provenance.*`` columns (named without the prefix)."""
    runs = results.runs
    columns = [column for column in RUN_COLUMNS if column in runs]
    columns += [column for column in runs.columns if column.startswith(PROVENANCE)]
    order = [column for column in ("started_at", "run_id") if column in runs]
    frame = runs[columns].sort_values(order, kind="stable").reset_index(drop=True)
    return frame.rename(columns=lambda column: column.removeprefix(PROVENANCE))


def report_page(
    results: Results,
    by: list[str],
    figures: Path,
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
    compare: CompareSpec | None = None,
) -> Page:
    """The results page of ``results`` grouped by ``by`` (see the module)."""
    sections = [groups_section(results, by, resamples, seed)]
    if compare is not None:
        sections.append(compare_section(results, by, compare, resamples, seed))
    certificates = certificate_page_section(results, by)
    sections += [certificates] if certificates is not None else []
    sections += [figures_section(results, figures), runs_section(results, by)]
    subtitle = (
        f"{results.folder}: {len(results.runs)} runs ({status_text(results.runs['status'])}), "
        f"{grouped_text(by)}."
    )
    return Page(f"Report: {results.folder.name}", subtitle, sections, provenance(results))


def write_html(
    results: Results,
    by: list[str],
    directory: Path,
    figures: Path,
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
    compare: CompareSpec | None = None,
) -> Path:
    """Write the results page to ``directory/index.html`` and return its path."""
    page = report_page(results, by, figures, resamples=resamples, seed=seed, compare=compare)
    return write_page(page, directory)
