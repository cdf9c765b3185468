"""Options that change nothing are refused, and ``validate`` lists every run it cannot make.

A sweep whose runs differ only in options they do not read would store one computation
under several run ids; an option of ``base`` that no run reads is a typo in intent. Both
are one line naming the option and why (``phbench.sweep.expand``). A config with several
runs that cannot be made gets one line per problem in one call.
"""

from __future__ import annotations

import sys
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import pytest
import yaml
from cli_runner import run_cli
from in_process_plugins import registered

from phbench import Parameter, System, Task, diagonal_matrix, hookimpl
from phbench.cli.main import main
from phbench.errors import PhbenchError
from phbench.sweep.config import parse_config
from phbench.sweep.expand import expand

SHORT = {"iters": 1, "batch": 2, "horizon": 0.1, "test": 2, "eval_horizon": 0.1}


class CartOnSpring(System):
    """Two masses on a spring, a force on the first only (n = 2, m = 1): underactuated.
    H = (p1^2 + p2^2) / (2 m) + k (q1 - q2)^2 / 2 + k q2^2 / 2, g = (1, 0)^T, D = c I."""

    name = "cart_on_spring"
    n, m = 2, 1
    angles, periodic = (False, False), (False, False)
    parameters = {
        "mass": Parameter(1.0, "kg", admissible="positive"),
        "stiffness": Parameter(1.0, "N/m", admissible="positive"),
        "friction": Parameter(0.1, "N s/m", admissible="nonnegative"),
    }
    tasks = {"regulation": Task("regulation", (0.0, 0.0), (-1.0, 1.0), (-1.0, 1.0))}

    def mass_inv(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [1.0 / self.mass, 1.0 / self.mass])

    def potential(self, xp: Any, q: Any) -> Any:
        stretch = q[:, 0] - q[:, 1]
        return 0.5 * self.stiffness * (stretch**2 + q[:, 1] ** 2)

    def input_matrix(self, xp: Any, q: Any) -> Any:
        ones = xp.ones_like(q[:, :1])
        return xp.stack([ones, 0.0 * ones], axis=1)

    def damping(self, xp: Any, q: Any) -> Any:
        return diagonal_matrix(xp, q, [self.friction, self.friction])


class CartToRest(CartOnSpring):
    """The same plant with a second task, declared its default."""

    name = "cart_to_rest"
    tasks = {
        **CartOnSpring.tasks,
        "rest": Task("rest", (0.5, 0.5), (-1.0, 1.0), (-1.0, 1.0)),
    }
    default_task = "rest"


@hookimpl
def phbench_systems() -> list[type[System]]:
    return [CartOnSpring, CartToRest]


def underactuated_plant() -> AbstractContextManager[None]:
    """``cart_on_spring`` in the process-wide registry while the block runs."""
    return registered(sys.modules[__name__], "cart-test")


def write(tmp_path: Path, options: dict[str, Any], sweep: dict[str, Any], **base: Any) -> Path:
    config = {
        "name": "refusals",
        "experiment": {"kind": base.pop("kind", "policy")},
        "base": {"system": {"name": "planar"}, "task": "swingup", **base, "options": options},
        "sweep": sweep,
    }
    path = tmp_path / "refusals.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def problems(path: Path) -> list[str]:
    """The lines of the error that expanding the config at ``path`` raises."""
    with pytest.raises(PhbenchError) as error:
        expand(parse_config(yaml.safe_load(path.read_text()), str(path)), str(path))
    return str(error.value).splitlines()


def test_a_perturbation_under_the_exact_paradigm_is_refused(tmp_path: Path) -> None:
    options = {"controller": "oes", "perturbation": {"mass": 0.1}, **SHORT}
    result = run_cli("validate", str(write(tmp_path, options, {"seeds": [0, 1]})))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [
        f"error: {tmp_path / 'refusals.yaml'}: base.options.perturbation: no run of this "
        "sweep reads it: paradigm 'exact' has no perturbed design model"
    ]


def test_hidden_swept_for_a_gain_controller_is_one_line(tmp_path: Path) -> None:
    sweep = {"grid": {"base.options.hidden": [32, 64]}, "seeds": [0, 1]}
    path = write(tmp_path, {"controller": "pd_plus", **SHORT}, sweep)
    result = run_cli("validate", str(path))
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"error: {path}: sweep.grid.base.options.hidden: controller 'pd_plus' does not read "
        "it, so runs that differ only in it would compute the same thing under different "
        "ids (2 runs)"
    ]


def test_an_option_some_run_reads_and_an_ignored_zip_value_are_kept(tmp_path: Path) -> None:
    """hidden in base is read by oes; the zip row (pd_plus, hidden 16) is one run."""
    sweep = {
        "grid": {"base.options.controller": ["oes", "pd_plus"]},
        "zip": [{"base.options.eta": [1e-3, 1e-2], "base.options.hidden": [16, 32]}],
        "seeds": [0],
    }
    path = write(tmp_path, {"controller": "oes", "hidden": 8, **SHORT}, sweep)
    runs = expand(parse_config(yaml.safe_load(path.read_text()), str(path)), str(path))
    assert len(runs) == 4


@pytest.mark.parametrize(
    ("option", "value", "controller", "why"),
    [
        ("rtol", 1e-6, "oes", "method 'rk4' has no tolerances"),
        ("gain_grid", False, "oes", "controller 'oes' has no gains to start from a grid"),
        ("scalar_lr", 0.5, "oes", "controller 'oes' has no scalar parameters"),
        ("lr", 1e-2, "eb_pbc", "controller 'eb_pbc' has only scalar parameters"),
        ("rho", 0.1, "neural", "L_diss is off"),
        ("kappa", 0.1, "neural", "controller 'neural' does not read it"),
    ],
)
def test_each_kind_of_unread_option_names_its_reason(
    tmp_path: Path, option: str, value: Any, controller: str, why: str
) -> None:
    path = write(tmp_path, {"controller": controller, option: value, **SHORT}, {"seeds": [0]})
    [line] = problems(path)
    assert f"base.options.{option}: no run of this sweep reads it: {why}" in line


def test_the_loop_options_of_colearn_are_refused_under_a_known_plant(tmp_path: Path) -> None:
    options = {"controller": "oes", "paradigm": "exact", "model_hidden": 32, **SHORT}
    path = write(tmp_path, options, {"seeds": [0]}, kind="colearn")
    [line] = problems(path)
    assert line.endswith(
        "base.options.model_hidden: no run of this sweep reads it: paradigm 'exact' does not "
        "run the co-learning loop"
    )


def test_validate_names_every_refused_controller_in_one_call(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = {
        "grid": {"base.options.controller": ["oes", "pd_plus", "eb_pbc", "neural"]},
        "seeds": [0, 1],
    }
    path = write(
        tmp_path,
        {"controller": "oes", **SHORT},
        sweep,
        system={"name": "cart_on_spring"},
        task="regulation",
    )
    with underactuated_plant():
        assert main(["validate", str(path), "--results", str(tmp_path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        f"error: {path}: sweep.grid.base.options.controller: controller {name!r} needs a "
        "fully actuated plant (m = n), got n = 2, m = 1 (2 runs)"
        for name in ("oes", "pd_plus", "eb_pbc")
    ]


@pytest.mark.parametrize(
    ("system", "task"),
    [("cart_on_spring", "regulation"), ("cart_to_rest", "rest"), ("planar", "swingup")],
)
def test_a_config_without_a_task_runs_the_systems_default_task(
    tmp_path: Path, system: str, task: str
) -> None:
    """``default_task``, else swingup where declared, else the first task: a plant without
    a swing-up needs no ``task:`` (nor ``--task``) on every command."""
    config = {
        "name": "default-task",
        "experiment": {"kind": "policy"},
        "base": {"system": {"name": system}, "options": {"controller": "neural", **SHORT}},
    }
    with underactuated_plant():
        [run] = expand(parse_config(config, "c.yaml"), "c.yaml")
    assert run.spec["task"] == task
