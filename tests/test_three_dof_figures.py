"""``phbench plot`` on a plant with three degrees of freedom (tests/three_dof.py: two
revolute joints and a prismatic one, fully actuated): every skipped figure kind names its
real cause, momenta and drawn plant parameters carry their units, and groups drawn on one
axes keep their markers visible.

One tiny policy sweep (torch float64): ``pd_plus`` and ``oes``, one seed each, scored over
6 drawn plants; the figures are drawn in this process and read off the matplotlib
figures (labels, markers), not off images.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import pytest
import three_dof
from tiny_options import POLICY

from phbench.cli.main import main
from phbench.registry import default_registry
from phbench.report.context import Context, Drawn
from phbench.report.data import Group, Results, groups, load_results
from phbench.report.figures import KINDS, draw_kind
from phbench.report.style import looks, momentum_label, momentum_unit
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep

CONTROLLER = "experiment.options.controller"
PLANTS = 6
N_REASON = "drawn for n <= 2 degrees of freedom, plant 'three_dof' has n = 3"
ONE_REASON = "drawn for n = 1 degree of freedom, plant 'three_dof' has n = 3"
CONFIG = {
    "name": "three",
    "experiment": {"kind": "policy"},
    "base": {
        "system": {"name": three_dof.NAME},
        "task": "reach",
        "backend": {"name": "torch", "dtype": "float64"},
        "options": POLICY | {"controller": "pd_plus", "robust_plants": PLANTS},
    },
    "sweep": {"zip": [{"base.options.controller": ["pd_plus", "oes"]}]},
}


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The sweep's folder, with ``three_dof`` registered while this module's tests run."""
    with three_dof.registered():
        parsed = parse_config(CONFIG, "three.yaml")
        root = tmp_path_factory.mktemp("three")
        report = run_sweep(parsed, "three.yaml", InProcess(), root, stream=io.StringIO())
        assert report.counts["ok"] == 2, report.counts
        yield report.folder


def context_of(results: Results) -> Context:
    by = [CONTROLLER]
    return Context(results, by, groups(results, by))


def drawn(results: Results, name: str) -> list[Drawn]:
    """The figures of the kind ``name``; fails if it skipped anything."""
    (kind,) = [kind for kind in KINDS if kind.name == name]
    figures, why, _ = draw_kind(context_of(results), kind)
    assert why is None and figures, why
    return figures


def why_skipped(results: Results, name: str) -> str | None:
    (kind,) = [kind for kind in KINDS if kind.name == name]
    figures, why, _ = draw_kind(context_of(results), kind)
    for figure in figures:
        plt.close(figure.figure)
    return why


def run_of(results: Results, controller: str) -> str:
    runs = results.runs
    return str(runs.loc[runs[CONTROLLER] == controller, "run_id"].item())


def test_potential_and_damping_skips_name_the_degrees_of_freedom(
    store: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Both controllers are passive and oes injects a learned damping: what keeps those
    figures out is n = 3, and ``phbench plot`` says so."""
    argv = ["plot", str(store), "--kind", "potential,damping", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert capsys.readouterr().out.splitlines() == [
        f"skipped potential: {N_REASON}",
        f"skipped damping: {N_REASON}",
    ]


def test_the_other_kinds_name_their_real_cause(store: Path) -> None:
    """A certificate over (q, p) and the model fit over q need n = 1; a certificate that
    does not apply says why; all-diverged episodes and undistributed drawn plants are
    named, and so are swept columns without test episodes; a store without the kind's data
    still says what the kind needs."""
    results = load_results(store)
    fixed, learned = run_of(results, "pd_plus"), run_of(results, "oes")
    note = "not applicable: controller 'oes' has no passivity structure"  # as if it had none
    certificates = pd.DataFrame(
        {
            "run_id": [fixed, fixed, learned],
            "check": ["certified_level", "bound_level", "passivity"],
            "model": "true",
            "value": [1.0, 0.5, float("nan")],
            "note": ["", "", note],
        }
    )
    errors = pd.DataFrame(
        {"run_id": fixed, "t": [0.0, 0.1], "err_mean": 0.1, "err_lo": 0.0, "err_hi": 0.2}
    )
    added = Results(
        results.folder,
        results.tables | {"certificates": certificates, "rollout_error": errors},
        results.swept,
    )
    reasons = f"run {learned}: {note}; {ONE_REASON}"  # in the groups' order: oes, pd_plus
    assert why_skipped(added, "certificate") == f"certificate: {reasons}"
    assert why_skipped(added, "model_fit") == f"model_fit: {ONE_REASON}"
    diverged = results.tables["episodes"].assign(diverged=True)
    every = Results(results.folder, results.tables | {"episodes": diverged}, results.swept)
    assert why_skipped(every, "distributions") == "distributions: every test episode diverged"
    robust = results.tables["robust_episodes"].assign(plant_inertia=0.5, plant_mass=1.0)
    fixed_plants = Results(results.folder, results.tables | {"robust_episodes": robust}, [])
    assert why_skipped(fixed_plants, "robustness") == (
        "robustness: no plant parameter varies over the drawn plants (none has a distribution)"
    )
    rho = "experiment.options.rho"
    swept = results.runs.assign(**{rho: [0.1, 0.2]})
    tables = {name: table for name, table in results.tables.items() if name != "episodes"}
    unscored = Results(results.folder, tables | {"runs": swept}, [rho])
    assert why_skipped(unscored, "sensitivity") == (
        "sensitivity: needs test episodes (its runs evaluate no controller)"
    )
    assert why_skipped(results, "certificate") == (
        "certificate: needs a run's certificate (option certificate)"
    )
    assert why_skipped(results, "model_fit") == (
        "model_fit: needs a port-Hamiltonian design model that is not the plant"
    )


def test_phase_portrait_momenta_carry_the_unit_of_their_coordinate(store: Path) -> None:
    """p_i is in N m s for the two angles and in kg m/s for the length."""
    figures = drawn(load_results(store), "phase")
    assert len(figures) == 2
    for figure in figures:
        labels = [(ax.get_xlabel(), ax.get_ylabel()) for ax in figure.figure.axes]
        plt.close(figure.figure)
        assert labels == [
            ("$q_1$ [rad]", "$p_1$ [N m s]"),
            ("$q_2$ [rad]", "$p_2$ [N m s]"),
            ("$q_3$ [m]", "$p_3$ [kg m/s]"),
        ]


def test_the_momentum_unit_follows_the_declared_coordinate_unit() -> None:
    """Declared units win over the angle rule; p is J s per the coordinate's unit."""
    torsional = default_registry().info("system", "torsional").factory
    assert momentum_label(torsional, 0) == "$p$ [N m s]"  # n = 1: no subscript

    class Degrees(three_dof.ThreeDof):
        units = ("deg", "rad", "mm")

    assert [momentum_label(Degrees, i) for i in range(3)] == [
        "$p_1$ [J s/deg]",
        "$p_2$ [N m s]",
        "$p_3$ [J s/mm]",
    ]
    assert momentum_unit("m") == "kg m/s"


def test_robustness_axes_carry_the_declared_parameter_units(store: Path) -> None:
    (figure,) = drawn(load_results(store), "robustness")
    labels = [ax.get_xlabel() for ax in figure.figure.axes if ax.get_visible()]
    plt.close(figure.figure)
    assert labels == ["inertia [kg m^2]", "mass [kg]"]  # the parameters with a distribution


def test_markers_of_groups_on_one_axes_stay_visible(store: Path) -> None:
    """Two controllers at the same success rate in a bin (at these toy sizes both fail
    every drawn plant) have coinciding points: each group has its own marker shape, drawn
    hollow, so neither hides the other."""
    (figure,) = drawn(load_results(store), "robustness")
    for ax in figure.figure.axes[:2]:
        lines = [container.lines[0] for container in ax.containers]
        assert len(lines) == 2
        assert len({line.get_marker() for line in lines}) == 2
        assert all(line.get_markerfacecolor() == "none" for line in lines)
    plt.close(figure.figure)


def test_groups_of_different_controllers_get_different_markers() -> None:
    groups_ = [Group((name,), name, (name,), name) for name in ("oes", "pd_plus", "neural")]
    markers = [look.marker for look in looks(groups_).values()]
    assert len(set(markers)) == 3
    styles = [look.line(True) for look in looks(groups_).values()]
    assert all(style["markerfacecolor"] == "none" for style in styles)
