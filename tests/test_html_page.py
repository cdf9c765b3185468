"""The HTML results page: ``phbench report FOLDER --html DIR`` and its page module.

The page holds the Markdown report's tables cell for cell (best values in bold), its figures
inline as PNG data URIs, a drill-down per group and the runs' provenance; it references
nothing outside itself; text is escaped; a bad ``--html`` is a one-line error.
"""

from __future__ import annotations

import base64
import json
import re
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from cli_runner import run_cli
from html_stores import as_markdown, compared_store, markdown_cells, page_parts
from tiny_stores import build

import phbench.results as results
from phbench.errors import PhbenchError
from phbench.report.html_page import Figure, Page, Section, Table, render_page, write_page

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compared_store(tmp_path_factory.mktemp("html"))


@pytest.fixture(scope="module")
def written(store: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    """(the report's --out folder, the page, its text) of a report with --compare."""
    root = tmp_path_factory.mktemp("written")
    out, html = root / "report", root / "page"
    args = ("--compare", "controller=oes,pd_plus", "--out", str(out), "--html", str(html))
    done = run_cli("report", str(store), *args)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == f"wrote {html / 'index.html'}"
    return out, html / "index.html", (html / "index.html").read_text(encoding="utf-8")


def test_the_page_holds_every_cell_and_number_of_the_markdown_tables(
    written: tuple[Path, Path, str],
) -> None:
    out, _, text = written
    tables = page_parts(text).tables
    table, compared = (
        markdown_cells((out / name).read_text()) for name in ("table.md", "compare.md")
    )
    assert len(table) == 3 and len(compared) == 4  # header + 2 groups; header + 3 metrics
    assert as_markdown(tables[0]) == table
    assert as_markdown(tables[1]) == compared
    assert any("**" in cell for row in table for cell in row)  # the best values, bold in both
    shown = {
        number
        for row in tables[0] + tables[1]
        for cell, _ in row
        for number in NUMBER.findall(cell)
    }
    for row in table[1:] + compared[1:]:
        for number in NUMBER.findall(" ".join(row)):
            assert number in shown, number


def test_the_page_is_self_contained(store: Path, written: tuple[Path, Path, str]) -> None:
    _, _, text = written
    parts = page_parts(text)
    assert not re.search(r"https?:", text, re.IGNORECASE)
    assert "<script" not in text and "<link" not in text
    assert all(link.startswith(("#", "data:image/png;base64,")) for link in parts.links)
    entries = json.loads((store / "figures" / "figures.json").read_text())
    assert len(parts.images) == len(entries) == 1
    png = base64.b64decode(parts.images[0].removeprefix("data:image/png;base64,"))
    assert png == (store / "figures" / entries[0]["png"]).read_bytes()


def test_the_page_drills_down_per_group_and_lists_every_run_s_provenance(
    store: Path, written: tuple[Path, Path, str]
) -> None:
    _, _, text = written
    runs = results.load(store)["runs"]
    tables = page_parts(text).tables
    drill, provenance = tables[2:4], tables[-1]
    assert len(tables) == 5 and text.count("<details>") == 3  # 2 groups, provenance
    for rows, controller in zip(drill, ("oes", "pd_plus"), strict=True):
        header = [cell for cell, _ in rows[0]]
        assert header[:3] == ["seed", "run_id", "status"] and "success_rate" in header
        mine = runs[runs["experiment.options.controller"] == controller].sort_values("seed")
        assert [[cell for cell, _ in row[:3]] for row in rows[1:]] == [
            [str(seed), run_id, status]
            for seed, run_id, status in mine[["seed", "run_id", "status"]].itertuples(index=False)
        ]
        success = [row[header.index("success_rate")][0] for row in rows[1:]]
        assert success == [f"{value:.4g}" for value in mine["metric.success_rate"]]
    header = [cell for cell, _ in provenance[0]]
    assert header[:5] == ["run_id", "seed", "status", "started_at", "wall_time_s"]
    assert {"phbench", "git_commit", "host", "versions"} <= set(header)
    assert sorted(row[0][0] for row in provenance[1:]) == sorted(runs["run_id"])


def test_a_store_without_controller_evaluations_gets_its_metrics_table(tmp_path: Path) -> None:
    folder = build("simulate", tmp_path / "store")
    out, html = tmp_path / "report", tmp_path / "page"
    done = run_cli("report", str(folder), "--out", str(out), "--html", str(html))
    assert done.returncode == 0, done.stderr
    tables = page_parts((html / "index.html").read_text(encoding="utf-8")).tables
    assert as_markdown(tables[0]) == markdown_cells((out / "table.md").read_text())
    assert "No figures yet" in (html / "index.html").read_text(encoding="utf-8")


def test_text_is_escaped() -> None:
    attack = "<script>alert(1)</script>"
    frame = pd.DataFrame({"<b>name</b>": [attack], "value": [0.123456]})
    page = Page(
        attack,
        subtitle="a & b",
        sections=[
            Section(
                attack,
                intro=f"`{attack}` and {attack}",
                tables=[Table(attack, frame, note=attack, key_columns=1)],
                details=[Section(attack, intro="inner")],
            )
        ],
        provenance=frame,
    )
    text = render_page(page)
    assert "<script" not in text and "<b>" not in text
    assert text.count("&lt;script&gt;alert(1)&lt;/script&gt;") >= 8
    assert "<code>&lt;script&gt;" in text and "a &amp; b" in text
    assert '<td class="num">0.1235</td>' in text  # a float, 4 significant digits, right


def test_a_figure_must_be_a_png(tmp_path: Path) -> None:
    page = Page("t", sections=[Section("s", figures=[Figure("c", b"GIF89a")])])
    with pytest.raises(PhbenchError, match="not a PNG image"):
        write_page(page, tmp_path)


def test_a_bad_html_folder_is_a_one_line_error(store: Path, tmp_path: Path) -> None:
    existing = tmp_path / "page.html"
    existing.write_text("not a folder")
    for target in (existing, existing / "inside"):
        out = tmp_path / f"out-{target.name}"
        done = run_cli("report", str(store), "--out", str(out), "--html", str(target))
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, done.stderr
        assert lines[0].startswith(f"error: --html {target}: ") and "not a folder" in lines[0]
        assert not out.exists()  # refused before any file was written


def test_the_template_is_package_data() -> None:
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = pyproject["tool"]["setuptools"]["package-data"]["phbench"]
    shipped = {path for pattern in patterns for path in (ROOT / "phbench").glob(pattern)}
    templates = set((ROOT / "phbench" / "report" / "templates").iterdir())
    assert templates and templates <= shipped
    assert "jinja2>=3.1" in pyproject["project"]["dependencies"]
