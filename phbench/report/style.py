"""How every figure looks: sizes for a two-column paper, fonts, one colour per controller.

Figures are ``COLUMN`` (3.4 in, one column) or ``TEXT`` (7.0 in, both columns) wide, saved
at ``DPI`` (300) as PNG and as PDF, with 7 pt text. A controller has the same colour in
every figure: ``CONTROLLER_COLOURS`` for the built-in plugins (Okabe-Ito colours, safe for
colour-blind readers), and a colour picked from ``EXTRA_COLOURS`` by a hash of its name for
any other. Groups of one controller that differ in other columns (e.g. rho) share its
colour and differ in line style and marker.

Output files never leave their folder: names are reduced to ``[A-Za-z0-9_.=-]``.
"""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

from phbench.errors import PhbenchError
from phbench.report.data import Group

COLUMN = 3.4
TEXT = 7.0
DPI = 300
DRAFT_DPI = 30  # a draft: every figure drawn and rendered, as a small PNG only
CONTROLLER_COLOURS: dict[str, str] = {
    "oes": "#0072B2",
    "pd_plus": "#D55E00",
    "eb_pbc": "#009E73",
    "neural": "#CC79A7",
}
EXTRA_COLOURS: tuple[str, ...] = ("#E69F00", "#56B4E9", "#F0E442", "#7F7F7F", "#8C564B")
NO_CONTROLLER = "#000000"
LINE_STYLES: tuple[str, ...] = ("-", "--", ":", "-.")
MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v")
TRUE_STYLE: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 1.0, "zorder": 3}
RC: dict[str, Any] = {
    "font.size": 7,
    "axes.titlesize": 7,
    "axes.labelsize": 7,
    "xtick.labelsize": 6,
    "ytick.labelsize": 6,
    "legend.fontsize": 6,
    "lines.linewidth": 1.0,
    "axes.linewidth": 0.6,
    "savefig.dpi": DPI,
    "pdf.fonttype": 42,
}


def controller_colour(name: str | None) -> str:
    """The fixed colour of a controller plugin (black for a group of several)."""
    if name is None:
        return NO_CONTROLLER
    if name in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[name]
    return EXTRA_COLOURS[zlib.crc32(name.encode()) % len(EXTRA_COLOURS)]


@dataclass(frozen=True)
class Look:
    """Colour, line style and marker of one group."""

    colour: str
    linestyle: str
    marker: str

    def line(self, markers: bool = False, **overrides: Any) -> dict[str, Any]:
        """Keyword arguments of ``Axes.plot`` for this look (markers of size 3 on request)."""
        style: dict[str, Any] = {"color": self.colour, "linestyle": self.linestyle}
        if markers:
            style |= {"marker": self.marker, "markersize": 3}
        return style | overrides


def looks(groups: list[Group]) -> dict[str, Look]:
    """Group label -> its look: the controller's colour, then a style per repeat."""
    seen: dict[str, int] = {}
    found = {}
    for group in groups:
        colour = controller_colour(group.controller)
        k = seen.get(colour, 0)
        seen[colour] = k + 1
        found[group.label] = Look(
            colour, LINE_STYLES[k % len(LINE_STYLES)], MARKERS[k % len(MARKERS)]
        )
    return found


def figure(width: float, height: float, rows: int = 1, columns: int = 1, **options: Any) -> Any:
    """(figure, axes (rows, columns)) of the given size in inches, constrained layout.

    Draw inside ``plt.rc_context(RC)`` (``phbench.report.figures.plot`` does) for the fonts.
    """
    return plt.subplots(
        rows, columns, figsize=(width, height), layout="constrained", squeeze=False, **options
    )


def legend(ax: Any) -> None:
    """The axes' legend without a frame, placed where it hides the least data. ``loc="best"``
    is asked for explicitly: matplotlib warns when the search for that place takes over a
    second (long trajectories on a busy machine) only if the location was left to default."""
    ax.legend(loc="best", frameon=False)


def legend_below(fig: Any, ax: Any) -> None:
    """The legend of ``ax``'s lines under the whole figure, two entries a row, without a
    frame: for panels too full of data for a legend inside them."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, frameon=False)


def coordinate_label(system: Any, index: int, rate: bool = False) -> str:
    """Axis label of q_i (or qdot_i with ``rate``) in the unit the system declares
    (``System.coordinate_units``: rad or m, per s for rates); no subscript when n = 1."""
    unit = system.coordinate_units()[index] + ("/s" if rate else "")
    symbol = r"\dot q" if rate else "q"
    subscript = f"_{index + 1}" if system.n > 1 else ""
    return f"${symbol}{subscript}$ [{unit}]"


def safe_stem(text: str) -> str:
    """A file name stem from any text: runs of other characters become ``_``."""
    stem = re.sub(r"[^A-Za-z0-9_.=-]+", "_", text).strip("._-")
    return stem or "figure"


def save(
    fig: Any, folder: Path, stem: str, draft: bool = False, pdf: bool = True
) -> tuple[Path, Path | None]:
    """Write ``fig`` as ``folder/stem.png`` (DPI) and, with ``pdf``, ``.pdf``, or with
    ``draft`` as a PNG at ``DRAFT_DPI`` only; close it; (png, pdf or None)."""
    folder.mkdir(parents=True, exist_ok=True)
    png, document = folder / f"{safe_stem(stem)}.png", folder / f"{safe_stem(stem)}.pdf"
    pdf = pdf and not draft
    for path in (png, document) if pdf else (png,):
        if path.resolve().parent != folder.resolve():
            raise PhbenchError(f"{path}: outside the figure folder {folder}")
        fig.savefig(path, dpi=DRAFT_DPI if draft else DPI)
    plt.close(fig)
    return png, document if pdf else None
