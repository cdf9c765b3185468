"""A self-contained HTML page of tables and figures: the page model and its writer.

A ``Page`` is a title, a subtitle, ``Section``s and a provenance table. A ``Section`` holds
an introduction, ``Table``s, ``Figure``s and its drill-down: nested sections, each rendered
as a collapsible ``<details>`` block. Text (introductions, notes) is plain: a blank line
parts two paragraphs and a span in backticks is set as code.

``write_page(page, directory)`` renders the page with the Jinja2 template
``templates/page.html.j2`` (package data; every value autoescaped) to
``DIRECTORY/index.html``: one file whose style sheet is inline and whose figures are inline
as base64 PNG ``data:`` URIs, with no script and no reference outside itself, so it opens
from disk in any browser and can be archived or mailed alone.
"""

from __future__ import annotations

import base64
import math
import numbers
import re
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import jinja2
import pandas as pd
from markupsafe import Markup, escape

from phbench.errors import PhbenchError

PAGE_NAME = "index.html"
TEMPLATE = "page.html.j2"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MISSING = "–"
LONG_TEXT = 48
CODE_SPAN = re.compile(r"`([^`\n]+)`")
PARAGRAPH_BREAK = re.compile(r"\n\s*\n")


@dataclass(frozen=True, eq=False)
class Table:
    """A table of ``frame``'s cells under its ``caption``, with ``note`` below it.

    Cells: text as it is, integers in full, floats at ``digits`` significant digits, a
    missing value (None, NaN) as "–". The first ``key_columns`` columns name the row (row
    headers). ``right``: the positions of the right-aligned columns; None: those of a
    numeric dtype (booleans aside). ``strong``: the (row, column) positions of the cells set
    in bold, such as the best values of a comparison."""

    caption: str
    frame: pd.DataFrame
    note: str = ""
    key_columns: int = 0
    right: frozenset[int] | None = None
    strong: frozenset[tuple[int, int]] = frozenset()
    digits: int = 4


@dataclass(frozen=True)
class Figure:
    """A PNG image (``png``: the file's bytes) with its ``caption``, under its ``title``
    (the image's alternative text: the title, else the caption)."""

    caption: str
    png: bytes
    title: str = ""


@dataclass(frozen=True)
class Section:
    """A titled part of a page: ``intro`` text, ``tables``, ``figures``, then ``details``,
    the sections of its drill-down, each collapsed under its title until opened."""

    title: str
    intro: str = ""
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    details: list[Section] = field(default_factory=list)


@dataclass(frozen=True, eq=False)
class Page:
    """A page: its ``title`` and ``subtitle``, its ``sections`` (listed in a table of
    contents) and, last, ``provenance``: a table of where its numbers come from (one row
    per run, the first column naming it), collapsed until opened; None: no such table."""

    title: str
    subtitle: str = ""
    sections: list[Section] = field(default_factory=list)
    provenance: pd.DataFrame | None = None


@dataclass(frozen=True)
class Cell:
    """A rendered table cell: its ``text``, whether it heads its row, is set in bold and is
    right-aligned."""

    text: str
    key: bool = False
    strong: bool = False
    right: bool = False

    @property
    def classes(self) -> str:
        """Its style classes: ``num`` (right-aligned), ``long`` (a text that may wrap: longer
        than ``LONG_TEXT`` characters; any other cell keeps to one line)."""
        flags = {"num": self.right, "long": len(self.text) > LONG_TEXT}
        return " ".join(name for name, on in flags.items() if on)


def cell_text(value: object, digits: int = 4) -> str:
    """A table value as text: ``digits`` significant digits for a float, "–" if missing."""
    if value is None or value is pd.NA or value is pd.NaT:
        return MISSING
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        number = float(value)
        return MISSING if math.isnan(number) else f"{number:.{digits}g}"
    return str(value)


def right_columns(table: Table) -> frozenset[int]:
    """The positions of the table's right-aligned columns (see ``Table.right``)."""
    if table.right is not None:
        return table.right
    dtypes = table.frame.dtypes
    return frozenset(
        position
        for position, dtype in enumerate(dtypes)
        if pd.api.types.is_numeric_dtype(dtype) and not pd.api.types.is_bool_dtype(dtype)
    )


def header_cells(table: Table) -> list[Cell]:
    """The column headers of ``table``, aligned as their columns."""
    right = right_columns(table)
    return [Cell(str(name), right=i in right) for i, name in enumerate(table.frame.columns)]


def table_rows(table: Table) -> list[list[Cell]]:
    """The rendered cells of ``table``, row by row."""
    right = right_columns(table)
    return [
        [
            Cell(
                cell_text(value, table.digits),
                key=column < table.key_columns,
                strong=(row, column) in table.strong,
                right=column in right,
            )
            for column, value in enumerate(values)
        ]
        for row, values in enumerate(table.frame.itertuples(index=False, name=None))
    ]


def data_uri(figure: Figure) -> str:
    """``data:image/png;base64,...``: the figure's PNG inline; an error if not a PNG."""
    if not figure.png.startswith(PNG_SIGNATURE):
        raise PhbenchError(f"figure {figure.title or figure.caption!r}: not a PNG image")
    return "data:image/png;base64," + base64.b64encode(figure.png).decode("ascii")


def prose(text: str) -> Markup:
    """Plain ``text`` as escaped HTML paragraphs (a blank line parts two), its spans in
    backticks as ``<code>``."""
    parts = [part.strip() for part in PARAGRAPH_BREAK.split(text) if part.strip()]
    html = (CODE_SPAN.sub(r"<code>\1</code>", str(escape(part))) for part in parts)
    return Markup("".join(f"<p>{part}</p>" for part in html))


def provenance_table(page: Page) -> Table | None:
    """The page's provenance as a table whose first column names each row."""
    if page.provenance is None:
        return None
    return Table("", page.provenance, key_columns=1)


@cache
def environment() -> jinja2.Environment:
    """The Jinja2 environment of the page template: autoescaped, strict about undefined
    names, with the filters ``header``, ``rows``, ``data_uri`` and ``prose``."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("phbench.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters.update(header=header_cells, rows=table_rows, data_uri=data_uri, prose=prose)
    return env


def render_page(page: Page) -> str:
    """The page's HTML text."""
    template = environment().get_template(TEMPLATE)
    return template.render(page=page, provenance=provenance_table(page))


def check_directory(directory: Path, option: str = "--html") -> None:
    """An error naming ``option`` unless ``directory`` is a folder or can be made one."""
    for path in (directory, *directory.parents):
        if path.exists() and not path.is_dir():
            raise PhbenchError(
                f"{option} {directory}: {path} is a file, not a folder (the page is written "
                f"to {option} DIR/{PAGE_NAME})"
            )


def write_page(page: Page, directory: Path, option: str = "--html") -> Path:
    """Write ``DIRECTORY/index.html`` (the folder made if needed) and return its path;
    ``option`` names the folder in an error."""
    check_directory(directory, option)
    text = render_page(page)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / PAGE_NAME
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise PhbenchError(
            f"{option} {directory}: cannot write {PAGE_NAME} ({error.strerror})"
        ) from error
    return path
