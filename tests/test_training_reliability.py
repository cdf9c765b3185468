"""The fixes of the seed failures that were training luck, each tested where it failed:

- a K*(t, z) trained on [0, T] and scored longer keeps its gains at T (it once grew past
  rk4's stability region at dt = 0.02 after T and blew a swung-up two-link pendulum up);
- a damping gain at its floor still gets a gradient (a saturated softplus passed e^-19);
- an evaluation whose metrics move when the step is halved is flagged;
- scalar parameters (gains, a constant damping) get their own learning rate.
"""

from __future__ import annotations

import numpy as np
import pytest

from phbench import PortHamiltonian, default_registry, softplus_with_slope_floor
from phbench.controller import ControllerSettings
from phbench.experiments.policy import SCALAR_LR, PolicyOptions, step_note
from phbench.nn import tree_map
from phbench.policy.evaluation import evaluate_controller, summarize

REGISTRY = default_registry()


def bound(system: str, backend: str = "torch") -> PortHamiltonian:
    return PortHamiltonian(REGISTRY.system(system), REGISTRY.backend(backend, dtype="float64"))


def trained_like_oes(ph: PortHamiltonian, horizon: float | None) -> tuple[object, dict]:
    """oes with K*(t, z) whose damping network depends strongly on t (random last layer,
    large weight on the time input), as a trained one may."""
    factory = REGISTRY.info("controller", "oes").factory
    controller = factory(ControllerSettings(hidden=8, damping="tz", time_horizon=horizon))
    task = ph.system.task("swingup")
    params = controller.init_params(np.random.default_rng(0), ph, task)
    rng = np.random.default_rng(1)
    params["damping"][0]["w"][-1, :] = 3.0  # the time input's row of the first layer
    params["damping"][-1]["w"] = rng.uniform(0.5, 1.0, params["damping"][-1]["w"].shape)
    return controller, params


def damping_at(controller: object, params: dict, ph: PortHamiltonian, t: float) -> np.ndarray:
    backend = ph.backend
    z = backend.asarray(np.array([[0.3, -0.2, 0.1, 0.4], [1.0, 0.5, -0.3, 0.0]]))
    gains = controller.damping_gains(backend.asarray(t), z, tree_map(backend.asarray, params), ph)
    return backend.to_numpy(gains)


@pytest.mark.parametrize("backend", ["torch", "jax"])
def test_time_varying_damping_is_held_at_its_training_horizon(backend: str) -> None:
    ph = bound("two_link", backend)
    held, params = trained_like_oes(ph, horizon=3.0)
    free, _ = trained_like_oes(ph, horizon=None)
    at_horizon = damping_at(held, params, ph, 3.0)
    np.testing.assert_array_equal(damping_at(held, params, ph, 5.0), at_horizon)
    np.testing.assert_array_equal(damping_at(held, params, ph, 40.0), at_horizon)
    # before T the hold changes nothing; without it the gains keep growing in t
    np.testing.assert_array_equal(
        damping_at(held, params, ph, 1.5), damping_at(free, params, ph, 1.5)
    )
    assert (damping_at(free, params, ph, 5.0) > at_horizon + 1.0).all()


@pytest.mark.parametrize("backend", ["torch", "jax"])
def test_a_saturated_damping_gain_still_gets_a_gradient(backend: str) -> None:
    be = REGISTRY.backend(backend, dtype="float64")
    xp = be.xp
    x = be.asarray(np.array([-30.0, -19.0, 0.0, 30.0]))

    def total(values: object) -> object:
        return xp.sum(softplus_with_slope_floor(xp, values, be.stop_gradient, 0.1))

    value, gradient = be.value_and_grad(total, x)
    slope = be.to_numpy(gradient)
    sigmoid = 1 / (1 + np.exp(-be.to_numpy(x)))
    np.testing.assert_allclose(slope, sigmoid + 0.1 * (1 - sigmoid), rtol=1e-12)
    assert slope[0] >= 0.1 and slope[1] >= 0.1  # plain softplus: 9e-14 and 5.6e-9
    expected = np.logaddexp(0.0, be.to_numpy(x)).sum()
    np.testing.assert_allclose(float(be.to_numpy(value)), expected, rtol=1e-12)


def pd_plus_on_planar(kd: float) -> tuple[object, dict, PortHamiltonian, object]:
    ph = bound("planar")
    task = ph.system.task("regulation")
    controller = REGISTRY.info("controller", "pd_plus").factory(ControllerSettings(kp=5.0, kd=kd))
    return controller, controller.init_params(np.random.default_rng(0), ph, task), ph, task


def test_an_evaluation_that_moves_with_the_step_is_flagged() -> None:
    """A derivative gain so large that the closed loop's fastest eigenvalue -kd / (m l^2)
    lies outside rk4's stability interval at dt = 0.02 (|lambda dt| > 2.79) and inside it
    at dt = 0.01: the episodes blow up at dt only."""
    controller, params, ph, task = pd_plus_on_planar(kd=200.0)
    stiff = evaluate_controller(controller, params, ph, task, count=8, horizon=1.0)
    assert stiff["diverged"].all() and stiff["step_sensitive"].all()
    summary = summarize(stiff)
    assert summary["step_sensitive_rate"] == 1.0
    assert summary["step_success_change"] == 0.0 and summary["step_effort_change"] > 1.0
    assert "(100.0% of the test episodes change)" in step_note("", summary)
    controller, params, ph, task = pd_plus_on_planar(kd=2.0)
    calm = summarize(evaluate_controller(controller, params, ph, task, count=8, horizon=1.0))
    # one of 8 episodes passes near the upright state and moves by 0.6 % in effort
    assert calm["step_sensitive_rate"] <= 0.125 and calm["step_effort_change"] < 0.005
    assert step_note("kept", calm) == "kept"
    unchecked = evaluate_controller(controller, params, ph, task, count=8, step_check=False)
    assert "step_sensitive" not in unchecked and "step_sensitive_rate" not in summarize(unchecked)


@pytest.mark.parametrize(
    ("options", "groups"),
    [
        ({"controller": "oes", "damping": "constant"}, (("damping", SCALAR_LR),)),
        ({"controller": "oes", "damping": "tz"}, ()),
        ({"controller": "pd_plus"}, (("log_kp", SCALAR_LR), ("log_kd", SCALAR_LR))),
        ({"controller": "eb_pbc", "scalar_lr": 0.05}, (("log_kp", 0.05), ("log_kd", 0.05))),
    ],
)
def test_scalar_parameters_train_at_their_own_learning_rate(options: dict, groups: tuple) -> None:
    settings = PolicyOptions.model_validate(options).policy_settings(seed=0).optimizer
    assert settings.groups == groups
    assert settings.lr == 3e-3 and settings.name == "adam" and settings.weight_decay == 1e-4


def test_the_policy_optimizer_is_an_option() -> None:
    options = {"controller": "oes", "optimizer": "radam", "lr": 1e-3, "weight_decay": 0.0}
    settings = PolicyOptions.model_validate(options).policy_settings(seed=0).optimizer
    assert (settings.name, settings.lr, settings.weight_decay) == ("radam", 1e-3, 0.0)
    assert settings.final_lr == pytest.approx(1e-5)


def test_the_controller_constants_follow_the_model_they_are_used_on() -> None:
    """After a model update the co-learning loop computes the controller's units again on
    the new model (``constants_on``); the trained parameters stay as they are."""
    from phbench.control_helpers import constants_on
    from phbench.controller import split_constants
    from phbench.policy.paradigms import perturbed_system

    plant = bound("two_link")
    heavier = PortHamiltonian(perturbed_system(plant.system, {"inertia": 1.0}), plant.backend)
    task = plant.system.task("swingup")
    controller, params = trained_like_oes(plant, horizon=3.0)
    moved = constants_on(controller, params, heavier, task)
    trained, constants = split_constants(controller, params)
    kept, fresh = split_constants(controller, moved)
    assert flatten_equal(kept, trained)
    expected = controller.init_params(np.random.default_rng(5), heavier, task)["scales"]
    np.testing.assert_allclose(fresh["scales"]["p"], expected["p"], rtol=1e-12)
    assert not np.allclose(fresh["scales"]["p"], constants["scales"]["p"])


def flatten_equal(a: dict, b: dict) -> bool:
    from phbench.nn import flatten_tree

    left, right = flatten_tree(a), flatten_tree(b)
    return left.keys() == right.keys() and all(np.array_equal(left[k], right[k]) for k in left)


def test_blown_up_policy_windows_are_left_out_of_the_model_data() -> None:
    """A policy designed on a poor warm-up model blew the true plant up: its windows (NaN,
    or states past the blow-up size) made the next fit's first loss NaN. They are left out
    and counted."""
    from phbench.colearn.steps import bounded_windows
    from phbench.models.data import Dataset

    z = np.zeros((4, 3, 2))
    z[1, 2, 0] = np.nan
    z[2, 1, 1] = 5e3
    data = Dataset(np.arange(3) * 0.01, z, np.zeros_like(z), np.zeros((4, 3, 1)), "momentum")
    kept, dropped = bounded_windows(data, 1e3)
    assert dropped == 2 and len(kept) == 2
    assert np.isfinite(kept.z).all() and np.abs(kept.z).max() < 1e3
