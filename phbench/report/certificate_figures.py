"""The certificate figure: where the true closed loop is passive with respect to H_d.

``certificate_maps``: per group (its lowest-seed run with a ``certificates`` table) on a
1-link plant, dH_d/dt on the TRUE plant at t = 0 over the domain D in (q, p) (W; blue where
H_d decays, red where it grows: the regions behind Theorem 1's residual xi), with the
certified sublevel set of H_d (solid, level c*) and the bound's sublevel set (dashed, level
c_r, when it lies in the plotted range) drawn, and the saved test trajectories on top.
The controller and its design model are rebuilt from the store
(``phbench.experiments.stored_runs.stored_run``), on the reference backend in float64. A run
that is not drawn is said to be, with its cause (``Context.skip``): a plant with n >= 2
(the map is over one q and one p), or a certificate that does not apply (a controller
without passivity structure).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import TwoSlopeNorm

from phbench.experiments.stored_runs import stored_run
from phbench.nn import tree_map
from phbench.registry import default_registry
from phbench.report import landscape
from phbench.report.context import Context, Drawn, not_drawn_for
from phbench.report.data import rows_of
from phbench.report.style import COLUMN, coordinate_label, figure, momentum_label
from phbench.sweep.store import Store

GRID = 121


def _not_certified(rows: Any, run_id: str) -> str:
    """Why a run's certificate has no certified level: the note of its ``passivity`` row
    (``not applicable: controller ... has no passivity structure``)."""
    passivity = rows.loc[rows["check"] == "passivity", "note"]
    notes = [text for text in passivity if isinstance(text, str) and text]
    return f"run {run_id}: {notes[0] if notes else 'its certificate has no certified level'}"


def _levels(rows: Any) -> tuple[float, float]:
    value = dict(zip(rows["check"], rows["value"], strict=True))
    return float(value["certified_level"]), float(value["bound_level"])


def _rate_map(run: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """q (G,), p (G,), dH_d/dt (G, G) on the true plant at t = 0 and H_d (G, G) over D."""
    backend = default_registry().reference_backend()
    controller, params, plant, design = run.closed_loop(backend)
    tree = tree_map(backend.asarray, params)
    task = run.task
    (q_low, q_high), (v_low, v_high) = task.q_extent(), task.qdot_extent()
    q = np.linspace(q_low[0], q_high[0], GRID)
    qdot = np.linspace(v_low[0], v_high[0], GRID)
    mesh_q, mesh_qdot = np.meshgrid(q, qdot, indexing="xy")
    points = [backend.asarray(mesh.reshape(-1, 1)) for mesh in (mesh_q, mesh_qdot)]
    z = plant.state(*points)

    def energy(x: Any) -> Any:
        return controller.desired_energy(x, tree, plant, task)

    with backend.no_graph():
        u = controller.control(0.0, z, tree, design, task)
        rate = plant.xp.sum(backend.grad(energy, z) * plant.dynamics(z, u), axis=-1)
        values = backend.to_numpy(energy(z)).reshape(GRID, GRID)
        momenta = backend.to_numpy(z)[:, 1].reshape(GRID, GRID)
    return q, momenta[:, 0], backend.to_numpy(rate).reshape(GRID, GRID), values


def certificate_maps(context: Context) -> list[Drawn]:
    results, drawn = context.results, []
    store = Store(results.folder)
    for group, run_id in context.representatives("certificates"):
        rows = rows_of(results, "certificates", run_id)
        if "certified_level" not in set(rows["check"]):
            context.skip(_not_certified(rows, run_id))
            continue
        row = results.row(run_id)
        n = landscape.plant_of(row).n
        if n != 1:
            context.skip(not_drawn_for(str(row["system.name"]), n, "n = 1 degree of freedom"))
            continue
        run = stored_run(store, run_id)
        certified, bound = _levels(rows)
        q, p, rate, energy = _rate_map(run)
        fig, axes = figure(COLUMN, 2.6)
        ax = axes[0, 0]
        limit = max(float(np.abs(rate).max()), 1e-12)
        norm = TwoSlopeNorm(vmin=-limit, vcenter=0.0, vmax=limit)
        mesh = ax.pcolormesh(q, p, rate, cmap="RdBu_r", norm=norm, shading="auto")
        fig.colorbar(mesh, ax=ax, label=r"$\dot H_d$ [W]")
        # linestyles explicit: matplotlib dashes negative levels of one-colour contours
        ax.contour(q, p, energy, levels=[certified], colors="black", linestyles="solid")
        if energy.min() < bound < energy.max():
            ax.contour(q, p, energy, levels=[bound], colors="black", linestyles="--")
        trajectories = rows_of(results, "trajectories", run_id)
        if "model" in trajectories.columns:
            for _, episode in trajectories[trajectories["model"] == "true"].groupby("episode"):
                ax.plot(episode["q1"], episode["p1"], color="0.2", linewidth=0.5, alpha=0.8)
        ax.plot(run.task.target_q, [0.0], marker="*", color="black", linestyle="none")
        ax.set_xlim(q[0], q[-1])
        ax.set_ylim(p.min(), p.max())
        ax.set_xlabel(coordinate_label(run.system, 0))
        ax.set_ylabel(momentum_label(run.system, 0))
        drawn.append(
            Drawn(
                f"certificate-{group.label}",
                f"Certificate: {group.label}",
                f"dH_d/dt on the true plant at t = 0 over the domain D (run {run_id}; blue: "
                f"H_d decays), the certified sublevel set H_d <= {certified:.3g} J (solid), "
                f"the bound's H_d <= {bound:.3g} J (dashed, when in range) and saved test "
                "trajectories.",
                fig,
            )
        )
    return drawn
