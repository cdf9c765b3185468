"""The co-learning loop: records per phase, policy-excited data from the true plant,
perturbed paradigms, evaluation on the true plant, the bookkeeping of the alternation (each
step freezes the other's parameters) and the CLI module."""

from __future__ import annotations

import io
import itertools
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd
import pytest

import phbench.colearn.loop as loop_module
from phbench import PortHamiltonian, default_registry
from phbench.colearn.loop import ColearnSettings, colearn
from phbench.colearn.steps import mixture, windows
from phbench.controller import ControllerSettings
from phbench.errors import PhbenchError
from phbench.learned_model import ModelChoice
from phbench.models import TrainSettings, collect, step_excitation
from phbench.nn import flatten_tree
from phbench.optim import OptimizerSettings
from phbench.policy.evaluation import evaluate_controller
from phbench.policy.known_plant import train_on_plant
from phbench.policy.paradigms import SEED_PERTURBATION, parameter_errors, perturbed_system
from phbench.policy.recorder import Recorder
from phbench.policy.records import RecordSettings, policy_of
from phbench.policy.training import PolicyDivergedError, PolicySettings
from phbench.progress import PhaseProgress
from phbench.simulate import sample_initial_states

REGISTRY = default_registry()
TINY_MODEL = ModelChoice.named(hidden=(8,))
TINY_RECORDS = RecordSettings(states=2, horizon=0.1, test=4, eval_horizon=0.4)
TINY_POLICY = PolicySettings(horizon=0.2, batch=4, iters=2, optimizer=OptimizerSettings(lr=0.01))
TINY = ColearnSettings(
    iters=2,
    warmup_states=4,
    policy_trajectories=2,
    policy_horizon=0.3,
    model=TINY_MODEL,
    warmup_fit=TrainSettings(epochs=2, batch_size=32),
    refit=TrainSettings(epochs=1, batch_size=32),
    policy=TINY_POLICY,
    records=TINY_RECORDS,
    gain_grid=False,  # not 120 gain points on 256 states per run (tests/test_policy.py has it)
)


def controller(name: str = "oes"):  # type: ignore[no-untyped-def]
    return REGISTRY.info("controller", name).factory(ControllerSettings(hidden=8))


@pytest.fixture(scope="module")
def torch_backend():  # type: ignore[no-untyped-def]
    return REGISTRY.backend("torch")


def test_loop_records_every_phase_of_every_iteration(torch_backend) -> None:  # type: ignore[no-untyped-def]
    system = REGISTRY.system("torsional")
    stream = io.StringIO()
    result = colearn(
        system,
        controller(),
        system.task("swingup"),
        torch_backend,
        TINY,
        PhaseProgress(TINY.phases(), TINY.iters, stream),
    )
    phases = [("warmup", 0), ("theta", 1), ("phi", 1), ("theta", 2), ("phi", 2)]
    assert (
        list(zip(result.iterations["phase"], result.iterations["iteration"], strict=True)) == phases
    )
    errors = result.model_error
    assert len(errors.query("phase != 'final'")) == 2 * len(phases)
    assert len(errors.query("phase == 'final'")) == 4
    assert set(errors["distribution"]) == {"step", "policy"}
    assert np.isfinite(errors[["derivative_error", "err_mean"]].to_numpy()).all()
    assert {"effort_u2", "terminal_error", "success_rate"} <= set(result.iterations)
    assert set(zip(result.curves["phase"], result.curves["iteration"], strict=True)) == set(phases)
    assert len(result.episodes) == TINY_RECORDS.test
    assert len(stream.getvalue().splitlines()) == len(phases)
    assert "phi" in stream.getvalue() and "left" in stream.getvalue()


def test_a_phase_line_says_what_it_counts() -> None:
    """[k/K] only with outer iterations, ``left`` only while phases are left, and ``nothing
    to train`` for a phase without a loss (a controller of constants only)."""
    stream = io.StringIO()
    colearning = PhaseProgress(phases=2, iterations=1, stream=stream)
    colearning("theta", 1, 0.5)
    colearning("phi", 1, 0.25)
    single = PhaseProgress(phases=1, iterations=0, stream=stream)
    single("phi", 0, None)
    theta, phi, fixed = stream.getvalue().splitlines()
    assert theta.startswith("[1/1] theta") and "loss" in theta and " left ~" in theta
    assert phi.startswith("[1/1] phi") and "left" not in phi
    assert fixed.startswith("phi") and "nothing to train" in fixed and "loss" not in fixed
    assert "[0/0]" not in fixed and "left" not in fixed


def test_a_phi_step_with_no_finite_state_ends_the_run_diverged(
    torch_backend,  # type: ignore[no-untyped-def]
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """As after a diverged model fit: the run keeps its records and the policy before."""
    original = loop_module.phi_step

    def diverging(controller, design, task, settings, phi, k, checkpoint):  # type: ignore[no-untyped-def]
        if k == 2:
            raise PolicyDivergedError("policy loss or gradient not finite in 10 steps in a row")
        return original(controller, design, task, settings, phi, k, checkpoint)

    monkeypatch.setattr(loop_module, "phi_step", diverging)
    system = REGISTRY.system("torsional")
    result = colearn(system, controller("pd_plus"), system.task("swingup"), torch_backend, TINY)
    assert result.status == "diverged"
    assert result.message == "phi-step 2: policy loss or gradient not finite in 10 steps in a row"
    assert result.iterations["phase"].tolist() == ["warmup", "theta", "phi", "theta"]
    assert len(result.episodes) == TINY_RECORDS.test  # the phi-step 1 policy on the plant


@pytest.mark.long
def test_joint_mode_has_one_phase_per_iteration(torch_backend) -> None:  # type: ignore[no-untyped-def]
    system = REGISTRY.system("torsional")
    settings = replace(TINY, iters=1, mode="joint")
    result = colearn(system, controller("pd_plus"), system.task("swingup"), torch_backend, settings)
    assert result.iterations["phase"].tolist() == ["warmup", "joint"]
    assert result.curves.query("phase == 'joint'")["step"].max() == TINY_POLICY.iters


def test_policy_excited_data_is_the_true_closed_loop(torch_backend) -> None:  # type: ignore[no-untyped-def]
    system = REGISTRY.system("torsional")
    task = system.task("swingup")
    plant = PortHamiltonian(system, torch_backend)
    design = PortHamiltonian(perturbed_system(system, SEED_PERTURBATION), torch_backend)
    oes = controller()
    params = oes.init_params(np.random.default_rng(3), design, task)
    params["potential"][-1]["w"] = np.full_like(params["potential"][-1]["w"], 0.5)
    policy = policy_of(oes, params, design, task)
    z0 = sample_initial_states(plant, task, 3, 7)
    data = collect(plant, policy, z0, 0.2, 0.01)
    # a direct rk4 rollout of the true plant under the same zero-order-held feedback
    z = z0
    for k in range(len(data.t)):
        u = policy(float(data.t[k]), z)
        np.testing.assert_allclose(data.z[:, k], z.detach().numpy(), atol=1e-12)
        np.testing.assert_allclose(data.u[:, k], u.detach().numpy(), atol=1e-12)
        f = lambda t, x, v: plant.dynamics(x, v)  # noqa: E731
        z = torch_backend.odeint(f, z, [0.0, 0.01], args=u)[-1]
    assert np.abs(data.u).max() > 0
    # the mixture keeps every policy window and the asked fraction of them
    step = step_excitation(plant, task, 4, horizon=0.1)
    cut = windows(data, len(step.t))
    assert len(cut) == 3 * (len(data.t) // len(step.t))
    mixed = mixture(step, cut, 0.5, 0)
    assert len(mixed) == 2 * len(cut)
    np.testing.assert_array_equal(mixed.z[-len(cut) :], cut.z)


def test_perturbed_parameters_differ_by_the_stated_relative_errors() -> None:
    torsional = REGISTRY.system("torsional")
    perturbed = perturbed_system(torsional, SEED_PERTURBATION)
    expected = {"stiffness": 0.1256, "friction": 0.0817, "inertia": 0.1131, "gravity": 0.1644}
    for name, value in torsional.values.items():
        relative = perturbed.values[name] / value - 1
        assert relative == pytest.approx(expected.get(name, 0.0), abs=1e-12)
    two_link = REGISTRY.system("two_link")
    errors = parameter_errors(two_link, SEED_PERTURBATION)
    assert errors["stiffness2"] == 0.1256 and errors["inertia1"] == 0.1131
    assert parameter_errors(REGISTRY.system("planar"), {"mass": 0.1}) == {"mass": 0.1}
    with pytest.raises(PhbenchError, match="neither"):
        perturbed_system(torsional, {"wingspan": 0.1})


def test_fixed_paradigms_are_evaluated_on_the_true_plant(torch_backend) -> None:  # type: ignore[no-untyped-def]
    system = REGISTRY.system("torsional")
    task = system.task("swingup")
    design_system = perturbed_system(system, SEED_PERTURBATION)
    pd_plus = controller("pd_plus")
    result = train_on_plant(
        system, design_system, pd_plus, task, torch_backend, TINY_POLICY, TINY_RECORDS
    )
    plant = PortHamiltonian(system, torch_backend)
    design = PortHamiltonian(design_system, torch_backend)
    on_truth = evaluate_controller(
        pd_plus, result.policy_params, plant, task, model=design, count=4, horizon=0.4
    )
    pd.testing.assert_frame_equal(result.episodes, on_truth)
    on_model = evaluate_controller(
        pd_plus, result.policy_params, design, task, model=design, count=4, horizon=0.4
    )
    assert not np.allclose(result.episodes["terminal_error"], on_model["terminal_error"])
    assert (result.model_error["derivative_error"] > 0).all()  # the design model is wrong


def flat_copy(tree: Any) -> dict[str, np.ndarray]:
    """A numpy copy of a parameter tree (numpy, torch or jax leaves), keyed by path."""
    return {
        key: np.array(value.detach() if hasattr(value, "detach") else value)
        for key, value in flatten_tree(tree).items()
    }


def same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[key], b[key]) for key in a)


@pytest.mark.parametrize("backend_name", ["torch", pytest.param("jax", marks=pytest.mark.long)])
def test_loop_bookkeeping(backend_name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each iteration adds its policy-excited windows to the pool; theta-step: phi's trained
    parameters frozen, its constants (the controller's units) those of the refitted model;
    phi-step: theta frozen (bit for bit); both steps do move; the final rows score the
    warm-up and the final model on the same closed-loop data."""
    backend = REGISTRY.backend(backend_name)
    seen: list[tuple[str, dict[str, np.ndarray], dict[str, np.ndarray]]] = []
    pools: list[int] = []
    original_call, original_mixture = Recorder.__call__, loop_module.mixture

    def recording(self, iteration, phase, design, params, curve, *steps, **used):  # type: ignore[no-untyped-def]
        seen.append((phase, flat_copy(design.system.params), flat_copy(params)))
        return original_call(self, iteration, phase, design, params, curve, *steps, **used)

    def counting(step, pool, mix, seed):  # type: ignore[no-untyped-def]
        pools.append(len(pool))
        return original_mixture(step, pool, mix, seed)

    monkeypatch.setattr(Recorder, "__call__", recording)
    monkeypatch.setattr(loop_module, "mixture", counting)
    system = REGISTRY.system("torsional")
    result = colearn(system, controller(), system.task("swingup"), backend, TINY)
    windows_per_rollout = round(TINY.policy_horizon / TINY.data_dt + 1) // round(
        TINY.step_horizon / TINY.data_dt + 1
    )
    per_iteration = TINY.policy_trajectories * windows_per_rollout
    assert pools == [k * per_iteration for k in range(1, TINY.iters + 1)]
    assert [phase for phase, _, _ in seen] == ["warmup", "theta", "phi", "theta", "phi"]
    trained = {key: value for key, value in seen[0][2].items() if not key.startswith("scales")}
    assert len(trained) < len(seen[0][2])  # oes has constants
    for (before, theta_0, phi_0), (after, theta_1, phi_1) in itertools.pairwise(seen):
        if after == "theta":
            kept = {key: phi_1[key] for key in trained}
            assert same({key: phi_0[key] for key in trained}, kept), (
                f"a theta-step moved phi (after {before})"
            )
            assert not same(theta_0, theta_1), "the theta-step did not move theta"
        else:
            assert same(theta_0, theta_1), "a phi-step changed theta"
            assert not same(phi_0, phi_1), "the phi-step did not move phi"
    final = result.model_error.query("phase == 'final'").set_index(["model", "distribution"])
    assert sorted(final.index) == [(m, d) for m in ("final", "warmup") for d in ("policy", "step")]
    last = result.model_error.query("phase == 'theta' and iteration == @TINY.iters")
    step_error = last.set_index("distribution").loc["step", "derivative_error"]
    assert final.loc[("final", "step"), "derivative_error"] == pytest.approx(step_error)
    assert final.loc[("warmup", "policy"), "derivative_error"] != pytest.approx(
        final.loc[("final", "policy"), "derivative_error"]
    )
