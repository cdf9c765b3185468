"""What the tests of the HTML results page share (importable as ``html_stores`` with tests/
on the path): a small sweep store to report on, and the cells of a Markdown table and of the
tables of an HTML page, to compare the two.

``compared_store(root)``: a ``policy`` sweep of oes and pd_plus over seeds 0 and 1 at the
toy sizes of tests/tiny_options.py on torch float64 (tests/tiny_stores.py's backend), with
the ``distributions`` figure of ``phbench plot`` in ``FOLDER/figures``.
"""

from __future__ import annotations

import io
from html.parser import HTMLParser
from pathlib import Path

from cli_runner import run_cli
from tiny_options import POLICY
from tiny_stores import TORCH

from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep

CONFIG = {
    "name": "compared",
    "experiment": {"kind": "policy"},
    "base": {"system": {"name": "torsional"}, "backend": TORCH, "options": POLICY},
    "sweep": {"grid": {"base.options.controller": ["oes", "pd_plus"]}, "seeds": [0, 1]},
}


def compared_store(root: Path) -> Path:
    """The store of ``CONFIG`` under ``root``, swept in-process, with its figure."""
    parsed = parse_config(CONFIG, "compared.yaml")
    folder = run_sweep(parsed, "compared.yaml", InProcess(), root, stream=io.StringIO()).folder
    plotted = run_cli("plot", str(folder), "--kind", "distributions")
    assert plotted.returncode == 0, plotted.stderr
    return folder


def markdown_cells(text: str) -> list[list[str]]:
    """The rows of the first Markdown table in ``text`` (header first, the alignment row
    left out), each a list of its cells' text with ``**`` bold marks kept."""
    rows: list[list[str]] = []
    for line in text.splitlines():
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if not all(set(cell) <= set("-:") and cell for cell in cells):
            rows.append(cells)
    return rows


class _Tables(HTMLParser):
    """Collects every <table> of a page: rows of (text, bold) cells, and every <img> src."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[list[list[tuple[str, bool]]]] = []
        self.images: list[str] = []
        self.links: list[str] = []
        self._cell: list[str] | None = None
        self._bold = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        found = dict(attrs)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell, self._bold = [], False
        elif tag == "strong" and self._cell is not None:
            self._bold = True
        elif tag == "img":
            self.images.append(found.get("src") or "")
        for name in ("href", "src"):
            if found.get(name) is not None:
                self.links.append(str(found[name]))

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append(("".join(self._cell).strip(), self._bold))
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def page_parts(html: str) -> _Tables:
    """The page's tables, images and link targets (``src`` and ``href``)."""
    parser = _Tables()
    parser.feed(html)
    parser.close()
    return parser


def as_markdown(rows: list[list[tuple[str, bool]]]) -> list[list[str]]:
    """Rows of (text, bold) cells written as ``markdown_cells`` reads them (``**x**``)."""
    return [[f"**{text}**" if bold else text for text, bold in row] for row in rows]
