"""``phbench report``'s files: the comparison table as Markdown, LaTeX, CSV, and ``report.md``.

Written to the output folder (default ``FOLDER/report``): ``table.md``, ``table.tex``
(booktabs), ``table.csv`` (every number of ``phbench.report.tables.comparison_table``, full
precision) for the formats asked, with ``--compare`` also ``compare.md`` and ``compare.csv``
(``phbench.report.compare``), and always ``report.md``: the Markdown tables, the
definitions behind it, the runs' stability certificates (when stored) and every figure that
``phbench plot`` listed in the index of its folder (``figures.json``), embedded by a path
relative to the report.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pandas as pd

from phbench.errors import PhbenchError
from phbench.report.bootstrap import RESAMPLES
from phbench.report.certificate_section import certificate_section
from phbench.report.compare import CompareSpec, comparison, markdown_comparison
from phbench.report.data import Results, short_name
from phbench.report.metrics import latex_metrics, markdown_metrics, metric_names, metrics_table
from phbench.report.tables import comparison_table, evaluated, latex_table, markdown_table
from phbench.sweep.files import read_json

FORMATS: tuple[str, ...] = ("md", "tex", "csv")
FIGURE_INDEX = "figures.json"


def check_formats(formats: list[str]) -> list[str]:
    """The formats, checked against ``FORMATS``."""
    unknown = [name for name in formats if name not in FORMATS]
    if unknown or not formats:
        raise PhbenchError(
            f"--format {','.join(unknown) or '(empty)'!s}: known formats are {', '.join(FORMATS)}"
        )
    return list(dict.fromkeys(formats))


def figure_entries(figures: Path) -> list[dict[str, Any]]:
    """The index entries (file, kind, caption) of ``figures`` whose PNG exists."""
    index = figures / FIGURE_INDEX
    if not index.exists():
        return []
    entries = read_json(index)
    if not isinstance(entries, list) or not all(
        isinstance(entry, dict) and isinstance(entry.get("png"), str) for entry in entries
    ):
        raise PhbenchError(
            f"{index}: not a figure index (a list of entries with 'png'); rerun phbench plot"
        )
    return [
        entry
        for entry in entries
        if Path(entry["png"]).name == entry["png"] and (figures / entry["png"]).is_file()
    ]


def success_criteria(results: Results) -> str:
    """What success means for the runs' tasks, in their plants' units: ``‖q_T − q*‖ < 0.05
    rad`` (``task.success_radius`` and ``System.coordinate_units``), one clause per
    system and task when they differ; the radius alone for a plant not installed here."""
    from phbench.registry import default_registry

    pairs = results.runs[["system.name", "task"]].drop_duplicates().itertuples(index=False)
    clauses = []
    for system, task in sorted(pairs):
        try:
            factory = default_registry().info("system", str(system)).factory
            radius = factory().task(str(task)).success_radius
        except PhbenchError:
            clauses.append(f"below the task's success radius ({system}, {task})")
            continue
        units = sorted(set(factory.coordinate_units()))
        unit = units[0] if len(units) == 1 else "in each coordinate's unit"
        clauses.append(f"< {radius:g} {unit} ({system}, {task})")
    return "‖q_T − q*‖ " + "; ".join(clauses)


def definitions(results: Results, resamples: int, seed: int) -> str:
    """The paragraph below the comparison table: what its cells mean and how its intervals
    are drawn."""
    return (
        "Every episode is a test state of the task run in closed loop on the TRUE plant. "
        "Effort: ∫₀ᵀ |u|² dt; terminal error: ‖z_T − z*‖ (periodic angles wrapped); both over "
        f"the episodes that did not diverge (`div. ep.` counts those). Success: "
        f"{success_criteria(results)}, over every episode (a diverged one is never a "
        "success). IQM: the mean of the middle 50 % of the episodes. 95 % CI: percentile "
        "bootstrap of the mean, "
        f"{resamples} resamples (training seeds with replacement, then the test states with "
        f"replacement; bootstrap seed {seed}). Bold: the highest success rate, and the lowest "
        "effort and error among the groups with the highest success rate. `failed` runs "
        "have no episodes; `diverged` runs are kept.\n"
    )


def report_markdown(
    results: Results,
    by: list[str],
    table: pd.DataFrame,
    markdown: str,
    figures: Path,
    out: Path,
    *,
    resamples: int,
    seed: int,
    compared: str = "",
) -> str:
    """The text of ``report.md`` (``compared``: the Markdown of a paired comparison)."""
    counts = results.runs["status"].value_counts()
    status = ", ".join(f"{name} {counts.get(name, 0)}" for name in ("ok", "failed", "diverged"))
    grouped = ", ".join(f"`{short_name(column)}`" for column in by) or "nothing (one group)"
    lines = [
        f"# Report: {results.folder.name}",
        "",
        f"{len(results.runs)} runs ({status}) grouped by {grouped}; "
        f"{int(table['episodes'].sum())} test episodes."
        if "episodes" in table
        else "",
        "",
        markdown,
        definitions(results, resamples, seed) if "episodes" in table else "",
        *(["## Paired comparison", "", compared] if compared else []),
        *certificate_section(results, by),
        "## Figures",
        "",
    ]
    entries = figure_entries(figures)
    if not entries:
        lines.append(f"No figures yet: run `phbench plot {results.folder}`.")
    for entry in entries:
        link = Path(os.path.relpath(figures / entry["png"], out)).as_posix()
        lines += [f"### {entry['title']}", "", f"![{entry['title']}]({link})", ""]
        lines += [entry["caption"], ""]
    return "\n".join(lines).rstrip() + "\n"


def write_report(
    results: Results,
    by: list[str],
    formats: list[str],
    out: Path,
    figures: Path,
    *,
    resamples: int = RESAMPLES,
    seed: int = 0,
    compare: CompareSpec | None = None,
) -> tuple[str, str, list[Path]]:
    """(Markdown table, Markdown of the paired comparison or "", written files): the table
    files of ``formats``, the paired comparison's files when ``compare`` and ``report.md``.

    Runs that evaluate no controller (``tables.evaluated``) get the table of their summary
    metrics instead (``phbench.report.metrics``)."""
    options = {"resamples": resamples, "seed": seed}
    if evaluated(results):
        table = comparison_table(results, by, **options)
        markdown, latex = markdown_table(table, by), latex_table(table, by)
    else:
        names = metric_names(results)
        table = metrics_table(results, by, **options)
        markdown, latex = markdown_metrics(table, by, names), latex_metrics(table, by, names)
    compared = ""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if compare is not None:
        pairs = comparison(results, by, compare, resamples=resamples, seed=seed)
        compared = markdown_comparison(pairs, by, compare)
        pairs.to_csv(out / "compare.csv", index=False)
        (out / "compare.md").write_text(compared)
        written += [out / "compare.md", out / "compare.csv"]
    texts = {"md": markdown, "tex": latex}
    for name in check_formats(formats):
        path = out / f"table.{name}"
        if name == "csv":
            table.to_csv(path, index=False)
        else:
            path.write_text(texts[name])
        written.append(path)
    report = out / "report.md"
    report.write_text(
        report_markdown(
            results,
            by,
            table,
            markdown,
            figures,
            out,
            resamples=resamples,
            seed=seed,
            compared=compared,
        )
    )
    return markdown, compared, [*written, report]
