"""What a plant author needs, end to end through the commands a user types: per-coordinate
initial boxes with fixed coordinates, a length coordinate in metres, a fixed-gain
controller without passivity structure, an underactuated plant with a freely named task,
and one-line errors for nonphysical parameters and misspelled names."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
from cli_runner import run_cli
from distributions import install_distribution, run_phbench

from phbench import PhbenchError, Task
from phbench.results import load
from phbench.testing import CHECKS
from phbench.testing.sweep_run import TINY  # the contract kit's one-run options

ARM = '''
import math

import numpy as np

from phbench import Parameter, System, Task, constant_matrix, hookimpl


class Arm(System):
    """A rotary-prismatic arm in a horizontal plane: q = (theta, r), M = diag(J + m r^2, m),
    a spring k (r - r0)^2 / 2 on the prismatic joint, both joints actuated."""

    name = "arm"
    n = 2
    m = 2
    angles = (True, False)
    periodic = (True, False)
    parameters = {
        "inertia": Parameter(0.5, "kg m^2", "hub inertia J", 0.4, 0.6, admissible="positive"),
        "mass": Parameter(1.0, "kg", "sliding mass m", 0.8, 1.2, admissible="positive"),
        "stiffness": Parameter(2.0, "N/m", "spring k", admissible="nonnegative"),
        "rest": Parameter(1.0, "m", "spring rest length r0", admissible="positive"),
        "friction": Parameter(0.1, "N s/m", "viscous damping", admissible="nonnegative"),
    }
    tasks = {
        "reach": Task(
            "reach",
            (math.pi / 2, 1.0),
            q_box=((0.0, math.pi), (0.7, 1.3)),
            qdot_box=(0.0, 0.0),
            doc="reach theta = pi/2, r = 1 m from rest",
        )
    }

    def mass_inv(self, xp, q):
        zero = xp.zeros_like(q[:, 0])
        first = 1.0 / (self.inertia + self.mass * q[:, 1] ** 2)
        second = zero + 1.0 / self.mass
        rows = [xp.stack([first, zero], axis=-1), xp.stack([zero, second], axis=-1)]
        return xp.stack(rows, axis=-2)

    def potential(self, xp, q):
        return 0.5 * self.stiffness * (q[:, 1] - self.rest) ** 2

    def input_matrix(self, xp, q):
        return constant_matrix(xp, q, [[1.0, 0.0], [0.0, 1.0]])

    def damping(self, xp, q):
        return constant_matrix(xp, q, [[self.friction, 0.0], [0.0, self.friction]])


@hookimpl
def phbench_systems():
    return [Arm]
'''

FIXED_GAIN = '''
import numpy as np

from phbench import Controller, hookimpl


class FixedGain(Controller):
    """PD plus potential compensation with untrained gains on a fully actuated plant:
    u = g^-1 (dV/dq - Kp (q - q*) - Kd qdot), the gains a constant of the tree. Passive
    with respect to H_d = p^T M^-1 p / 2 + (q - q*)^T Kp (q - q*) / 2; it declares no
    injected damping, so no certificate applies."""

    name = "pdg_fixed"
    passive = True
    needs_full_actuation = True
    constants = ("gains",)

    def init_params(self, rng, ph, task):
        return {"gains": {"kp": np.full(ph.n, 4.0), "kd": np.full(ph.n, 2.0)}}

    def _error(self, ph, q, task):
        return q - ph.backend.asarray(np.asarray(task.target_q, dtype=float))

    def control(self, t, z, params, ph, task):
        xp = ph.xp
        q, _ = ph.split(z)
        dv_dq = ph.backend.grad(lambda x: ph.system.potential(xp, x), q)
        gains = params["gains"]
        torque = dv_dq - gains["kp"] * self._error(ph, q, task) - gains["kd"] * ph.velocity(z)
        g = ph.system.input_matrix(xp, q)
        return xp.linalg.solve(g, torque[:, :, None])[:, :, 0]

    def desired_energy(self, z, params, ph, task):
        q, _ = ph.split(z)
        spring = 0.5 * ph.xp.sum(params["gains"]["kp"] * self._error(ph, q, task) ** 2, axis=-1)
        return ph.kinetic_energy(z) + spring


@hookimpl
def phbench_controllers():
    return [FixedGain]
'''

SPRINGS = '''
from phbench import Parameter, System, Task, constant_matrix, diagonal_matrix, hookimpl


class TwoSprings(System):
    """Two carts in a row, coupled by springs, a force on the first only (m = 1 < n = 2):
    H = p1^2 / (2 m1) + p2^2 / (2 m2) + k1 x1^2 / 2 + k2 (x2 - x1)^2 / 2."""

    name = "two_springs"
    n = 2
    m = 1
    angles = (False, False)
    periodic = (False, False)
    parameters = {
        "mass": Parameter(1.0, "kg", "each cart's mass", admissible="positive"),
        "stiffness": Parameter(1.0, "N/m", "each spring", admissible="nonnegative"),
        "friction": Parameter(0.2, "N s/m", "each cart's damping", admissible="nonnegative"),
    }
    tasks = {"hold": Task("hold", (0.0, 0.0), (-0.5, 0.5), (-0.5, 0.5), "bring both to rest")}

    def mass_inv(self, xp, q):
        return diagonal_matrix(xp, q, [1.0 / self.mass, 1.0 / self.mass])

    def potential(self, xp, q):
        return 0.5 * self.stiffness * (q[:, 0] ** 2 + (q[:, 1] - q[:, 0]) ** 2)

    def input_matrix(self, xp, q):
        return constant_matrix(xp, q, [[1.0], [0.0]])

    def damping(self, xp, q):
        return diagonal_matrix(xp, q, [self.friction, self.friction])


@hookimpl
def phbench_systems():
    return [TwoSprings]
'''

CONTROLLERS = ("oes", "pd_plus", "eb_pbc", "neural")
#: Every check of the kit but its one-run sweep, which these tests make themselves, through
#: ``phbench sweep``, with more controllers and the report and plot commands.
PER_CALL_CHECKS = [
    arg for check in sorted(set(CHECKS) - {"sweep_run"}) for arg in ("--check", check)
]


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    site = tmp_path_factory.mktemp("site")
    modules = {"arm_system": ARM, "arm_controller": FIXED_GAIN, "two_springs": SPRINGS}
    install_distribution(site, "plant-authors", "0.1", modules)
    return site


def only(*names: str) -> dict[str, str]:
    """The test plugins, the policy kind and ``names`` of the built-ins."""
    plugins = ("arm_system", "arm_controller", "two_springs", "policy", *names)
    return {"PHBENCH_PLUGINS": ",".join(plugins)}


def config(
    folder: Path, name: str, system: str, task: str, controllers: list[str], certify: str = ""
) -> Path:
    """A policy sweep of ``controllers`` on ``system``, tiny, on torch in float64; the
    certificate of the controllers named in ``certify`` only (the others' costs tens of
    seconds on a 2-link plant and is tested elsewhere)."""
    lines = {
        "name": name,
        "experiment": {"kind": "policy"},
        "base": {
            "system": {"name": system},
            "task": task,
            "backend": {"name": "torch", "dtype": "float64"},
            "options": {"controller": controllers[0], **TINY},
        },
        "sweep": {
            "seeds": [0],
            "zip": [
                {
                    "base.options.controller": controllers,
                    "base.options.certificate": [name in certify for name in controllers],
                }
            ],
        },
    }
    path = folder / f"{name}.yaml"
    path.write_text(json.dumps(lines))  # JSON is YAML
    return path


@pytest.mark.long
def test_arm_with_a_fixed_gain_controller_passes_the_kit_and_sweeps(
    site: Path, tmp_path: Path
) -> None:
    env = only(*CONTROLLERS, "torch")
    kit = run_phbench(site, "check-plugin", "arm", "pdg_fixed", *PER_CALL_CHECKS, env=env)
    assert kit.returncode == 0, kit.stdout + kit.stderr
    assert " 0 failed" in kit.stdout.splitlines()[-1]

    path = config(tmp_path, "arm", "arm", "reach", ["pdg_fixed", "oes", "pd_plus"], "pdg_fixed")
    swept = run_phbench(site, "sweep", str(path), "--results", str(tmp_path), env=env)
    assert swept.returncode == 0, swept.stderr
    tables = load(tmp_path / "arm")
    runs = tables["runs"]
    assert runs["status"].tolist() == ["ok"] * 3, runs["error"].tolist()
    fixed_run = runs.loc[runs["experiment.options.controller"] == "pdg_fixed", "run_id"].item()
    lines = [line for line in swept.stderr.splitlines() if fixed_run[:8] in line]
    [phase] = [line for line in lines if " phi " in f"{line} " and " step " not in line]
    assert "nothing to train" in phase and "nan" not in phase, lines  # its gains are constants
    certificates = tables["certificates"].merge(runs[["run_id", "experiment.options.controller"]])
    fixed = certificates[certificates["experiment.options.controller"] == "pdg_fixed"]
    assert fixed["check"].tolist() == ["passivity"]
    assert fixed["note"].item().startswith("not applicable: controller 'pdg_fixed'")
    episodes = tables["episodes"]
    assert (episodes["qdot0_1"] == 0).all() and (episodes["qdot0_2"] == 0).all()
    assert episodes["q0_1"].between(0.0, 3.1416).all()
    assert episodes["q0_2"].between(0.7, 1.3).all()

    report = run_phbench(site, "report", str(tmp_path / "arm"), env=env)
    assert report.returncode == 0, report.stderr
    assert "pdg_fixed" in report.stdout
    plot = run_phbench(site, "plot", str(tmp_path / "arm"), "--kind", "phase", env=env)
    assert plot.returncode == 0, plot.stderr
    index = json.loads((tmp_path / "arm" / "figures" / "figures.json").read_text())
    labels = {label for entry in index for pair in entry["axis_labels"] for label in pair}
    assert {"$q_1$ [rad]", "$q_2$ [m]"} <= labels


def test_underactuated_plant_skips_what_does_not_apply_and_trains_neural(
    site: Path, tmp_path: Path
) -> None:
    env = only(*CONTROLLERS, "torch")
    kit = run_cli("check-plugin", "two_springs", *PER_CALL_CHECKS, env=env, site=site)
    assert kit.returncode == 0, kit.stdout + kit.stderr
    skipped = [line for line in kit.stdout.splitlines() if " skip " in f" {line} "]
    for name in ("oes", "pd_plus", "eb_pbc"):
        assert any(f"two_springs-{name}-torch" in line for line in skipped), kit.stdout
        reasons = [line for line in skipped if f"-{name}-" in line]
        assert all("needs a fully actuated plant (m = n)" in line for line in reasons)
    for name in ("oes", "pd_plus", "eb_pbc"):
        path = config(tmp_path, f"springs-{name}", "two_springs", "hold", [name])
        refused = run_cli("validate", str(path), env=env, site=site)
        assert refused.returncode == 2
        assert refused.stderr.splitlines() == [
            f"error: {path}: sweep.zip.0.base.options.controller: controller {name!r} needs a "
            "fully actuated plant (m = n), got n = 2, m = 1"
        ]
    path = config(tmp_path, "springs-neural", "two_springs", "hold", ["neural"])
    swept = run_cli("sweep", str(path), "--results", str(tmp_path), env=env, site=site)
    assert swept.returncode == 0, swept.stderr
    runs = load(tmp_path / "springs-neural")["runs"]
    assert runs["status"].tolist() == ["ok"]
    assert runs["experiment.options.iters"].tolist() == [TINY["iters"]]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ("simulate", "planar", "--param", "mass=-1"),
            "system 'planar' parameter 'mass' must be positive (> 0), got -1.0",
        ),
        (
            ("simulate", "planar", "--param", "mass=0"),
            "system 'planar' parameter 'mass' must be positive (> 0), got 0.0",
        ),
        (
            ("simulate", "torsional", "--param", "friction=-0.1"),
            "system 'torsional' parameter 'friction' must be non-negative (>= 0), got -0.1",
        ),
    ],
)
def test_nonphysical_parameters_are_one_line_errors(
    args: tuple[str, ...], message: str, tmp_path: Path
) -> None:
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode == 2
    name = args[-1].split("=")[0]
    assert result.stderr.splitlines() == [f"error: phbench simulate: --param {name}: {message}"]


@pytest.mark.parametrize(
    ("base", "where", "message"),
    [
        (
            {"system": {"name": "planar", "parameters": {"mass": -1.0}}},
            "base.system.parameters.mass",
            "system 'planar' parameter 'mass' must be positive (> 0), got -1.0",
        ),
        (
            {"system": {"name": "planar"}, "options": {"controller": "oess"}},
            "base.options.controller",
            "unknown controller 'oess' (known: ",
        ),
    ],
)
def test_validate_refuses_what_a_run_would(
    tmp_path: Path, base: dict, where: str, message: str
) -> None:
    kind = "policy" if "options" in base else "simulate"
    body = {"name": "bad", "experiment": {"kind": kind}, "base": {"task": "swingup", **base}}
    path = tmp_path / "bad.yaml"
    path.write_text(json.dumps(body))
    result = run_cli("validate", str(path))
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1
    assert result.stderr.startswith(f"error: {path}: {where}: {message}"), result.stderr


@pytest.mark.parametrize(
    ("box", "message"),
    [
        ((1.0, 0.0), "q_box = (1.0, 0.0) is not finite with low <= high"),
        (((0.0, 1.0),) * 3, "give one (low, high) pair or 2 pairs, one per coordinate"),
        ((0.0, float("inf")), "is not finite with low <= high"),
        ("wide", "q_box = 'wide' is not numbers"),
    ],
)
def test_a_malformed_box_names_the_task_and_the_box(box: object, message: str) -> None:
    with pytest.raises(PhbenchError, match="task 'reach': ") as raised:
        Task("reach", (0.0, 0.0), q_box=box)  # type: ignore[arg-type]
    assert message in str(raised.value)


def test_per_coordinate_and_fixed_boxes_sample_as_declared() -> None:
    task = Task("reach", (0.0, 1.0), q_box=((0.0, 3.0), (0.7, 1.3)), qdot_box=(0.0, 0.0))
    (q_low, q_high), (v_low, v_high) = task.q_limits(), task.qdot_limits()
    assert q_low.tolist() == [0.0, 0.7] and q_high.tolist() == [3.0, 1.3]
    assert v_low.tolist() == [0.0, 0.0] == v_high.tolist()
    assert task.qdot_extent()[0].tolist() == [-1.0, -1.0]  # widened for grids and figures
    shared = Task("x", (0.0, 0.0), q_box=(-1.0, 2.0))
    assert shared.q_limits()[0].tolist() == [-1.0, -1.0]


def test_the_cost_follows_the_declaration_not_the_name() -> None:
    assert textwrap.dedent(SPRINGS).count("cost=") == 0  # "hold" declares nothing
    assert Task("hold", (0.0,)).cost == "quadratic"
    assert Task("regulation", (0.0,)).cost == "quadratic"
    with pytest.raises(PhbenchError, match="cost must be one of likelihood, quadratic"):
        Task("hold", (0.0,), cost="l2")  # type: ignore[arg-type]
