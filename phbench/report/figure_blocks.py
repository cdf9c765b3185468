"""Figure blocks of the generated docs: a ``phbench plot`` figure drawn from the archive.

A block ``<!-- phbench figure FOLDER --kind KIND [--by COLUMNS] -->`` in a Markdown file
stands for the figures of kind ``KIND`` that ``phbench plot FOLDER --kind KIND --by
COLUMNS`` draws. Each is kept next to the Markdown file as
``figures/<FOLDER's name>-<stem>.png`` (``phbench.report.style.save``, 300 dpi) with the
data it plots beside it, ``figures/<FOLDER's name>-<stem>.json`` (``figure_data``), and the
block's text embeds each with its title and caption:

    ![title](figures/models-torsional-data_efficiency.png)

    *title.* caption

A figure is stale when its PNG or its data file is missing or its data differ from a fresh
drawing's (``same_data``: every number within a relative 1e-9, or an absolute 1e-12 near
0, every text equal), so a rerun that moves a single plotted point fails
``phbench docs --check``. The data, not the
pixels, are compared: pixels depend on the matplotlib and FreeType builds that rasterize
the text (a glyph's anti-aliasing differs between them where the figure does not), and a
tolerance on pixels loose enough for that would pass a point moved by less than a few
pixels. So ``--check`` never renders a figure, and ``phbench docs`` writes the PNG and its
data only when they are stale: a PNG is a rendering of the data beside it.

``figure_data`` records, in JSON: the figure's size, the texts of its legends and, per axes,
its title, axis labels and scales, every line's (x, y) points, every collection's offsets,
path vertices and colour values (markers, bands, error bars, contours), every image's array
and every text with its position. Non-finite numbers are written as JSON's ``NaN`` and
``Infinity`` extensions (Python's ``json`` reads them back).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from phbench.errors import PhbenchError
from phbench.report.style import safe_stem

#: where a Markdown file's figures live, relative to its folder
FIGURE_FOLDER = "figures"
#: relative and absolute tolerances of "the same plotted number"
RTOL, ATOL = 1e-9, 1e-12


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise PhbenchError(f"docs block 'figure': {message}")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="phbench figure (docs block)", add_help=False)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--kind", required=True)
    parser.add_argument("--by", type=lambda text: [p for p in text.split(",") if p])
    return parser


def _numbers(values: Any) -> Any:
    """An array (masked entries NaN) as nested lists of floats; None for None."""
    if values is None:
        return None
    return np.ma.filled(np.ma.asarray(values, dtype=float), np.nan).tolist()


def _legend_texts(legend: Any) -> list[str]:
    return [text.get_text() for text in legend.get_texts()] if legend is not None else []


def _collection_data(collection: Any) -> dict[str, Any]:
    return {
        "offsets": _numbers(collection.get_offsets()),
        "paths": [_numbers(path.vertices) for path in collection.get_paths()],
        "array": _numbers(collection.get_array()),
    }


def _axes_data(ax: Any) -> dict[str, Any]:
    return {
        "title": ax.get_title(),
        "xlabel": ax.get_xlabel(),
        "ylabel": ax.get_ylabel(),
        "xscale": ax.get_xscale(),
        "yscale": ax.get_yscale(),
        "lines": [_numbers(line.get_xydata()) for line in ax.lines],
        "collections": [_collection_data(collection) for collection in ax.collections],
        "images": [_numbers(image.get_array()) for image in ax.images],
        "texts": [[text.get_text(), *_numbers(text.get_position())] for text in ax.texts],
        "legend": _legend_texts(ax.get_legend()),
    }


def figure_data(fig: Any) -> dict[str, Any]:
    """What a matplotlib figure plots, independent of how it is rendered (see the module)."""
    return {
        "size_in": _numbers(fig.get_size_inches()),
        "legends": [_legend_texts(legend) for legend in fig.legends],
        "axes": [_axes_data(ax) for ax in fig.axes],
    }


def same_data(left: Any, right: Any) -> bool:
    """Whether two figures' data (``figure_data``, or JSON read back) agree: the same keys,
    lengths and texts, numbers a and b with |a - b| <= max(RTOL max(|a|, |b|), ATOL) (NaN
    equal to NaN)."""
    if isinstance(left, dict):
        return (
            isinstance(right, dict)
            and left.keys() == right.keys()
            and all(same_data(left[key], right[key]) for key in left)
        )
    if isinstance(left, list):
        return (
            isinstance(right, list) and len(left) == len(right) and all(map(same_data, left, right))
        )
    if isinstance(left, float) and isinstance(right, float):
        both_nan = math.isnan(left) and math.isnan(right)
        return both_nan or math.isclose(left, right, rel_tol=RTOL, abs_tol=ATOL)
    return type(left) is type(right) and left == right


@dataclass
class BlockFigure:
    """One figure of a block: its files' stem beside the Markdown file, its title and
    caption, and the matplotlib figure (open until ``refresh`` closes or saves it)."""

    name: str
    title: str
    caption: str
    figure: Any


def draw(words: list[str], root: Path) -> list[BlockFigure]:
    """Draw the block ``figure FOLDER --kind KIND [--by COLUMNS]`` (``words`` after
    ``figure``; FOLDER under ``root``); an error if it draws nothing. Call inside
    ``plt.rc_context(RC)``."""
    from phbench.report.context import Context
    from phbench.report.data import grouping, groups, load_results
    from phbench.report.figures import check_kinds, draw_kind

    args = _parser().parse_args(words)
    (kind,) = check_kinds([args.kind])
    results = load_results(root / args.folder)
    by = grouping(results, args.by)
    drawn, why, _ = draw_kind(Context(results, by, groups(results, by)), kind)
    if not drawn:
        raise PhbenchError(f"docs block 'figure {' '.join(words)}': drew nothing ({why})")
    return [
        BlockFigure(
            safe_stem(f"{args.folder.name}-{safe_stem(figure.stem)}"),
            figure.title,
            figure.caption,
            figure.figure,
        )
        for figure in drawn
    ]


def _text(figures: list[BlockFigure]) -> str:
    """The block's Markdown: each figure's image link, then its title and caption."""
    lines = []
    for figure in figures:
        lines += [
            f"![{figure.title}]({FIGURE_FOLDER}/{figure.name}.png)",
            "",
            f"*{figure.title}.* {figure.caption}",
            "",
        ]
    return "\n".join(lines)


def _dumps(value: Any, indent: str = "") -> str:
    """``value`` as JSON, a list of numbers or texts on one line (a plotted point a line)."""
    inner = indent + " "
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(key)}: {_dumps(item, inner)}" for key, item in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(value, list) and any(isinstance(item, dict | list) for item in value):
        return "[\n" + ",\n".join(inner + _dumps(item, inner) for item in value) + f"\n{indent}]"
    return json.dumps(value)


def _read_data(path: Path) -> Any:
    """The data file's JSON, or None when it is missing or not JSON."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _is_stale(figure: BlockFigure, folder: Path, data: dict[str, Any]) -> bool:
    committed = _read_data(folder / f"{figure.name}.json")
    return not (folder / f"{figure.name}.png").is_file() or not same_data(data, committed)


def refresh(words: list[str], root: Path, markdown: Path, write: bool) -> tuple[str, bool]:
    """(the block's fresh text, whether a committed figure is stale) for the block in
    ``markdown``; with ``write`` each stale figure's PNG and data are written anew."""
    import matplotlib.pyplot as plt

    from phbench.report.style import RC, save

    folder = markdown.parent / FIGURE_FOLDER
    stale = False
    with plt.rc_context(RC):
        figures = draw(words, root)
        for figure in figures:
            data = figure_data(figure.figure)
            figure_stale = _is_stale(figure, folder, data)
            if write and figure_stale:
                save(figure.figure, folder, figure.name, pdf=False)
                (folder / f"{figure.name}.json").write_text(_dumps(data) + "\n")
            plt.close(figure.figure)
            stale = stale or figure_stale
    return _text(figures), stale
