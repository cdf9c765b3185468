"""The shapes of a plugin's outputs, checked once where a run meets the plugin: a run of a
controller whose u lost its input axis, or of a plant whose code has more joints than it
declares, fails with one line naming the plugin and the shape it owes (``phbench.shapes``),
not with an ``IndexError`` from the core."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import broken_plugins
import pytest
from cli_runner import run_cli
from distributions import install_distribution

import phbench.controller
from phbench import PortHamiltonian, default_registry
from phbench.results import load
from phbench.shapes import ShapeError
from phbench.testing.sweep_run import TINY


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder where the broken plugins are installed as a distribution."""
    site = tmp_path_factory.mktemp("site")
    source = Path(broken_plugins.__file__).read_text()
    install_distribution(site, "broken-plugins", "0.1", {"broken_plugins": source})
    return site


def failed_run(result: Any, folder: Path) -> str:
    """The error of the one failed run stored in ``folder``, after checking that the command
    exited 1 and printed no traceback."""
    assert result.returncode == 1, result.stdout + result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    runs = load(folder)["runs"]
    assert runs["status"].tolist() == ["failed"]
    return str(runs["error"].item())


def test_a_sweep_of_a_controller_with_a_flat_u_fails_in_one_line(
    site: Path, tmp_path: Path
) -> None:
    config = {
        "name": "flat",
        "experiment": {"kind": "policy"},
        "base": {
            "system": {"name": "good_spring"},
            "task": "regulation",
            "backend": {"name": "torch", "dtype": "float64"},
            "options": {**TINY, "controller": "flat_output", "certificate": False},
        },
    }
    path = tmp_path / "flat.yaml"
    path.write_text(json.dumps(config))
    env = {"PHBENCH_PLUGINS": "broken_plugins,torch,policy"}
    args = ("sweep", str(path), "--workers", "1", "--results", str(tmp_path))
    result = run_cli(*args, env=env, site=site)
    line = (
        "controller 'flat_output' returned u of shape (4,) for a batch of 4 states; "
        "expected (4, 1) = (B, m)"
    )
    assert failed_run(result, tmp_path / "flat") == line
    assert f"seed=0: {line}" in result.stderr


@pytest.mark.parametrize(
    ("system", "backend", "line"),
    [
        (
            "third_joint",
            "torch",
            "system 'third_joint' declares n = 2, m = 2, but mass_inv returned shape "
            "(7, 3, 3) for q of shape (7, 2), expected (7, 2, 2) = (B, n, n)",
        ),
        (  # JAX clamps q[:, 2] to q[:, 1]: the probe runs on the reference backend
            "third_coordinate",
            "jax",
            "system 'third_coordinate' declares n = 2, m = 2, but potential, given q of shape "
            "(7, 2) = (B, n), raised IndexError: index 2 is out of bounds for dimension 1 "
            "with size 2",
        ),
    ],
)
def test_simulating_a_plant_with_more_joints_than_declared_fails_in_one_line(
    site: Path, tmp_path: Path, system: str, backend: str, line: str
) -> None:
    env = {"PHBENCH_PLUGINS": f"broken_plugins,torch,{backend},simulate"}
    args = ("simulate", system, "--task", "regulation", "--backend", backend, "--horizon", "0.1")
    result = run_cli(*args, "--results", str(tmp_path), env=env, site=site)
    assert failed_run(result, tmp_path / "simulate") == line


def test_binding_a_plant_with_wrong_shapes_names_it() -> None:
    backend = default_registry().reference_backend()
    with pytest.raises(ShapeError, match=r"^system 'third_joint' declares n = 2, m = 2, but "):
        PortHamiltonian(broken_plugins.ThirdJoint(), backend)


def test_u_is_checked_once_per_controller(monkeypatch: pytest.MonkeyPatch) -> None:
    """The first call of a controller object checks its u; the others only compute it."""
    calls: list[tuple[int, ...]] = []
    check = phbench.controller.check_input
    monkeypatch.setattr(
        phbench.controller,
        "check_input",
        lambda name, u, z, m: calls.append(tuple(u.shape)) or check(name, u, z, m),
    )
    backend = default_registry().reference_backend()
    ph = PortHamiltonian(broken_plugins.Spring(), backend)
    task = ph.system.task("regulation")
    controller = broken_plugins.EnergyPump()
    params = backend.parameters(controller.init_params(None, ph, task))  # type: ignore[arg-type]
    z = backend.asarray([[0.1, 0.2], [0.3, -0.1], [0.0, 0.5]])
    for t in (0.0, 0.1, 0.2):
        controller.control(backend.asarray(t), z, params, ph, task)
    assert calls == [(3, 1)]
    with pytest.raises(ShapeError, match=r"'flat_output' returned u of shape \(3,\)"):
        broken_plugins.FlatOutput().control(backend.asarray(0.0), z, params, ph, task)


class Reshaped(broken_plugins.FlatOutput):
    """The flat u of its parent, reshaped to (B, m): a law built on ``super().control``."""

    name = "reshaped"

    def control(self, t: Any, z: Any, params: Any, ph: Any, task: Any) -> Any:
        return super().control(t, z, params, ph, task)[:, None]


def test_a_law_built_on_its_parents_is_checked_on_its_own_u() -> None:
    backend = default_registry().reference_backend()
    ph = PortHamiltonian(broken_plugins.Spring(), backend)
    task = ph.system.task("regulation")
    controller = Reshaped()
    params = backend.parameters(controller.init_params(None, ph, task))  # type: ignore[arg-type]
    z = backend.asarray([[0.1, 0.2], [0.3, -0.1]])
    u = controller.control(backend.asarray(0.0), z, params, ph, task)
    assert tuple(u.shape) == (2, 1)
