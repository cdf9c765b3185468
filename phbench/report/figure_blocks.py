"""Figure blocks of the generated docs: a ``phbench plot`` figure drawn from the archive.

A block ``<!-- phbench figure FOLDER --kind KIND [--by COLUMNS] -->`` in a Markdown file
stands for the figures of kind ``KIND`` that ``phbench plot FOLDER --kind KIND --by
COLUMNS`` draws (its PNGs, ``phbench.report.style.save``). They are kept next to the
Markdown file as ``figures/<FOLDER's name>-<stem>.png`` and the block's text embeds each
with its title and caption:

    ![title](figures/models-torsional-data_efficiency.png)

    *title.* caption

A figure is stale when its file is missing or its pixels differ from a fresh drawing
(pixels, not bytes: the PNG's compression may differ between zlib builds where the drawing
does not), so a rerun that moves a single point fails ``phbench docs --check``.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from phbench.errors import PhbenchError
from phbench.report.style import safe_stem

#: where a Markdown file's figures live, relative to its folder
FIGURE_FOLDER = "figures"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise PhbenchError(f"docs block 'figure': {message}")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="phbench figure (docs block)", add_help=False)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--kind", required=True)
    parser.add_argument("--by", type=lambda text: [p for p in text.split(",") if p])
    return parser


@dataclass(frozen=True)
class FigureBlock:
    """What a figure block generates: its Markdown and its PNGs (name -> freshly drawn file)."""

    text: str
    pngs: dict[str, Path]


def draw(words: list[str], root: Path, scratch: Path) -> FigureBlock:
    """Draw the block ``figure FOLDER --kind KIND [--by COLUMNS]`` (``words`` after
    ``figure``; FOLDER under ``root``) into ``scratch``; an error if it draws nothing."""
    from phbench.report.data import grouping, load_results
    from phbench.report.figures import check_kinds, plot

    args = _parser().parse_args(words)
    kinds = check_kinds([args.kind])
    results = load_results(root / args.folder)
    entries, skipped = plot(results, grouping(results, args.by), kinds, scratch)
    if not entries:
        raise PhbenchError(f"docs block 'figure {' '.join(words)}': drew nothing ({skipped})")
    lines, pngs = [], {}
    for entry in entries:
        name = safe_stem(f"{args.folder.name}-{entry['png']}")
        pngs[name] = scratch / entry["png"]
        lines += [
            f"![{entry['title']}]({FIGURE_FOLDER}/{name})",
            "",
            f"*{entry['title']}.* {entry['caption']}",
            "",
        ]
    return FigureBlock("\n".join(lines), pngs)


def same_pixels(left: Path, right: Path) -> bool:
    """Whether two PNG files hold the same image (shape and every pixel value)."""
    import matplotlib.image

    if not (left.is_file() and right.is_file()):
        return False
    a, b = matplotlib.image.imread(left), matplotlib.image.imread(right)
    return a.shape == b.shape and bool(np.array_equal(a, b))


def refresh(words: list[str], root: Path, markdown: Path, write: bool) -> tuple[str, bool]:
    """(the block's fresh text, whether a committed figure is stale) for the block in
    ``markdown``; with ``write`` the stale figures are replaced by the fresh ones."""
    folder = markdown.parent / FIGURE_FOLDER
    with tempfile.TemporaryDirectory() as scratch:
        block = draw(words, root, Path(scratch))
        stale = [name for name, png in block.pngs.items() if not same_pixels(png, folder / name)]
        if write and stale:
            folder.mkdir(parents=True, exist_ok=True)
            for name in stale:
                shutil.copyfile(block.pngs[name], folder / name)
    return block.text, bool(stale)
