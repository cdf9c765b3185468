"""``phbench plot``'s figure kinds and the driver that draws and indexes them.

Each kind (``KINDS``) draws what the store holds for it and nothing otherwise (a sweep
without a learned model has no ``model_fit``). What a kind leaves out is said with its
cause: the reasons the drawing gave (``Context.skip``: a plant with too many degrees of
freedom for a figure over a grid of q, a certificate that does not apply, ...), else, when
it drew nothing, what the kind needs (``FigureKind.needs``).

``plot`` writes ``<stem>.png`` and ``<stem>.pdf`` per figure into the output folder and the
index ``figures.json``: one entry per figure, ``kind``, ``png``, ``pdf``, ``title``,
``caption``, ``width_in`` and ``height_in`` (``report.md`` embeds the figures from it). A
run of some kinds only replaces their entries and keeps the others'.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt

from phbench.errors import PhbenchError
from phbench.report import (
    certificate_figures,
    control_figures,
    model_figures,
    result_figures,
    robustness_figures,
)
from phbench.report.context import Context, Drawn
from phbench.report.data import Results, groups
from phbench.report.document import FIGURE_INDEX
from phbench.report.style import RC, save


@dataclass(frozen=True)
class FigureKind:
    """A figure kind: its name (``--kind``), what it needs, and its drawing function."""

    name: str
    needs: str
    draw: Callable[[Context], list[Drawn]]


KINDS: tuple[FigureKind, ...] = (
    FigureKind("phase", "saved closed-loop trajectories", control_figures.phase_portraits),
    FigureKind("potential", "a passive controller's parameters", control_figures.shaped_potentials),
    FigureKind("damping", "a learned damping K* (oes)", control_figures.damping_snapshots),
    FigureKind("distributions", "test episodes", result_figures.distributions),
    FigureKind("profiles", "test episodes", result_figures.profiles),
    FigureKind("model_error", "a design model that is not the plant", model_figures.model_error),
    FigureKind(
        "model_fit",
        "a port-Hamiltonian design model that is not the plant",
        model_figures.model_fit,
    ),
    FigureKind("convergence", "co-learning outer iterations", result_figures.convergence),
    FigureKind("data_efficiency", "co-learning outer iterations", result_figures.data_efficiency),
    FigureKind("training", "policy checkpoints (option checkpoints)", result_figures.training),
    FigureKind(
        "robustness", "scores over drawn plants (robust_plants)", robustness_figures.robustness
    ),
    FigureKind("sensitivity", "a swept numeric column", result_figures.sensitivity),
    FigureKind("front", "a swept numeric column", result_figures.front),
    FigureKind(
        "certificate",
        "a run's certificate (option certificate)",
        certificate_figures.certificate_maps,
    ),
)
KIND_NAMES: tuple[str, ...] = tuple(kind.name for kind in KINDS)


def check_kinds(names: list[str] | None) -> list[FigureKind]:
    """The kinds named (all when None), in ``KINDS`` order; an error names the known ones."""
    if names is None:
        return list(KINDS)
    unknown = [name for name in names if name not in KIND_NAMES]
    if unknown or not names:
        raise PhbenchError(
            f"--kind {','.join(unknown) or '(empty)'}: known kinds are {', '.join(KIND_NAMES)}"
        )
    return [kind for kind in KINDS if kind.name in names]


def _entries(out: Path) -> list[dict[str, Any]]:
    index = out / FIGURE_INDEX
    try:
        return json.loads(index.read_text()) if index.is_file() else []
    except (OSError, ValueError):
        return []


def axis_labels(fig: Any) -> list[list[str]]:
    """(x label, y label) of every labelled axes of a figure, in drawing order."""
    pairs = [[ax.get_xlabel(), ax.get_ylabel()] for ax in fig.axes]
    return [pair for pair in pairs if any(pair)]


def draw_kind(context: Context, kind: FigureKind) -> tuple[list[Drawn], str | None, bool]:
    """(the figures of ``kind``, ``kind: why`` it left something out, or None, whether an
    error stopped it). The why is the reasons the drawing gave (``Context.skip``, joined by
    ``; ``; also when it drew other figures), else, when it drew nothing, what ``kind``
    needs; or the error that stopped it. Call inside ``plt.rc_context(RC)`` for the fonts."""
    context.skipped.clear()
    try:
        drawn = kind.draw(context)
    except PhbenchError as error:
        return [], f"{kind.name}: {error}", True
    if context.skipped:
        return drawn, f"{kind.name}: {'; '.join(context.skipped)}", False
    return drawn, None if drawn else f"{kind.name}: needs {kind.needs}", False


def plot(
    results: Results, by: list[str], kinds: list[FigureKind], out: Path, draft: bool = False
) -> tuple[list[dict[str, Any]], list[str], list[str]]:
    """Draw ``kinds``; (index entries of the new figures, ``kind: why`` of each kind that
    left something out: the cause, what it needs, or the error that stopped it, and the
    lines among those of an error; ``draw_kind``). The index ``out/figures.json`` keeps
    other kinds' entries. ``draft``: small PNGs only, no PDF (``phbench.report.style.save``)."""
    context = Context(results, by, groups(results, by))
    entries, skipped, failed = [], [], []
    with plt.rc_context(RC):
        for kind in kinds:
            drawn, why, error = draw_kind(context, kind)
            skipped += [why] if why else []
            failed += [why] if why and error else []
            for figure in drawn:
                width, height = figure.figure.get_size_inches()
                png, pdf = save(figure.figure, out, figure.stem, draft)
                entries.append(
                    {
                        "kind": kind.name,
                        "png": png.name,
                        "pdf": pdf.name if pdf else None,
                        "title": figure.title,
                        "caption": figure.caption,
                        "width_in": float(width),
                        "height_in": float(height),
                        "axis_labels": axis_labels(figure.figure),
                    }
                )
    names = {kind.name for kind in kinds}
    kept = [entry for entry in _entries(out) if entry.get("kind") not in names]
    order = {name: i for i, name in enumerate(KIND_NAMES)}
    index = sorted(kept + entries, key=lambda entry: order.get(entry["kind"], len(order)))
    out.mkdir(parents=True, exist_ok=True)
    (out / FIGURE_INDEX).write_text(json.dumps(index, indent=1))
    return entries, skipped, failed
