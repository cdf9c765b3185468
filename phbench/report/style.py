"""How every figure looks: sizes for a two-column paper, fonts, one colour per controller.

Figures are ``COLUMN`` (3.4 in, one column) or ``TEXT`` (7.0 in, both columns) wide, saved
at ``DPI`` (300) as PNG and as PDF, with 7 pt text. A controller has the same colour in
every figure: ``CONTROLLER_COLOURS`` for the built-in plugins (Okabe-Ito colours, safe for
colour-blind readers), and a colour picked from ``EXTRA_COLOURS`` by a hash of its name for
any other. Groups of one controller that differ in other columns (e.g. rho) share its
colour and differ in line style. Every group of a figure has its own marker shape
(``MARKERS``, in group order), drawn hollow: where several groups' points coincide (two
controllers at the same success rate) each marker stays visible around the others.

Axis labels carry units: a coordinate q_i in the unit its system declares
(``System.coordinate_units``: rad for an angle, m otherwise, unless the system names
others), its rate in that unit per s, and its momentum p_i = dL/dqdot_i in J s per that
unit (``momentum_unit``): N m s (kg m^2/s) for an angle, kg m/s for a length.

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
MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "<", ">", "p")
#: size (pt) and edge width (pt) of a group's hollow markers
MARKER_SIZE, MARKER_EDGE = 3.5, 0.8
#: the unit of the momentum conjugate to a coordinate in rad or m (J s/rad = N m s)
MOMENTUM_UNITS: dict[str, str] = {"rad": "N m s", "m": "kg m/s"}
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
        """Keyword arguments of ``Axes.plot`` (and ``Axes.errorbar``) for this look; on
        request its marker, hollow (``MARKER_SIZE``, ``MARKER_EDGE``)."""
        style: dict[str, Any] = {"color": self.colour, "linestyle": self.linestyle}
        if markers:
            style |= {
                "marker": self.marker,
                "markersize": MARKER_SIZE,
                "markerfacecolor": "none",
                "markeredgewidth": MARKER_EDGE,
            }
        return style | overrides


def looks(groups: list[Group]) -> dict[str, Look]:
    """Group label -> its look: the controller's colour and a line style per repeat of that
    colour; the k-th group's marker ``MARKERS[k]`` (cycling after ``len(MARKERS)``)."""
    seen: dict[str, int] = {}
    found = {}
    for index, group in enumerate(groups):
        colour = controller_colour(group.controller)
        k = seen.get(colour, 0)
        seen[colour] = k + 1
        found[group.label] = Look(
            colour, LINE_STYLES[k % len(LINE_STYLES)], MARKERS[index % len(MARKERS)]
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


def _subscript(system: Any, index: int) -> str:
    """``_i`` (1-based) of the i-th coordinate's symbol; none when n = 1."""
    return f"_{index + 1}" if system.n > 1 else ""


def coordinate_label(system: Any, index: int, rate: bool = False) -> str:
    """Axis label of q_i (or qdot_i with ``rate``) in the unit the system declares
    (``System.coordinate_units``: rad or m, per s for rates); no subscript when n = 1."""
    unit = system.coordinate_units()[index] + ("/s" if rate else "")
    symbol = r"\dot q" if rate else "q"
    return f"${symbol}{_subscript(system, index)}$ [{unit}]"


def momentum_unit(coordinate_unit: str) -> str:
    """The unit of the momentum p_i = dL/dqdot_i conjugate to a coordinate in
    ``coordinate_unit``: J s per that unit, ``MOMENTUM_UNITS`` for rad (N m s) and m
    (kg m/s), ``J s/<unit>`` for any other a system declares."""
    return MOMENTUM_UNITS.get(coordinate_unit, f"J s/{coordinate_unit}")


def momentum_label(system: Any, index: int) -> str:
    """Axis label of p_i in the unit implied by q_i's (``momentum_unit``); no subscript
    when n = 1."""
    unit = momentum_unit(system.coordinate_units()[index])
    return f"$p{_subscript(system, index)}$ [{unit}]"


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
