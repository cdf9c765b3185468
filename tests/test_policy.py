"""Policy optimization: costs, a short training run, the gain grid, evaluation on the true
plant (PD+ with the seed's gains swings the torsional pendulum up) and the CLI module."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from phbench import PortHamiltonian, default_registry
from phbench.control_helpers import input_scales
from phbench.controller import ControllerSettings
from phbench.errors import PhbenchError
from phbench.optim import OptimizerSettings
from phbench.policy import training
from phbench.policy.baselines import GainGrid, grid_for_run, grid_search
from phbench.policy.costs import CostSettings, state_error, terminal_cost
from phbench.policy.evaluation import evaluate_controller, summarize
from phbench.policy.recorder import curve_rows
from phbench.policy.training import PolicyObjective, PolicySettings, train_policy
from phbench.seeds import stream
from phbench.simulate import sample_initial_states


def bound(system: str, **parameters: float) -> PortHamiltonian:
    registry = default_registry()
    return PortHamiltonian(registry.system(system, **parameters), registry.backend("torch"))


def pd_plus(kp: float = 1.0, kd: float = 1.0):  # type: ignore[no-untyped-def]
    factory = default_registry().info("controller", "pd_plus").factory
    return factory(ControllerSettings(kp=kp, kd=kd))


def test_swingup_cost_is_terminal_quadratic_and_wraps_only_periodic_coordinates() -> None:
    settings = CostSettings()
    torsional, planar = bound("torsional"), bound("planar")
    z = torsional.backend.asarray([[math.pi + 2 * math.pi + 0.1, 0.2]])
    # torsional is not periodic: the error is 2 pi + 0.1; planar wraps it to 0.1
    for ph, q_error in ((torsional, 2 * math.pi + 0.1), (planar, 0.1)):
        task = ph.system.task("swingup")
        cost = ph.backend.to_numpy(terminal_cost(ph, z, task, settings))
        np.testing.assert_allclose(cost, [100 * q_error**2 + 10 * 0.2**2], rtol=1e-12)
        error = ph.backend.to_numpy(state_error(ph, z, task))
        np.testing.assert_allclose(error, [[q_error, 0.2]], rtol=1e-12)


def test_regulation_cost_is_the_gaussian_negative_log_likelihood() -> None:
    ph = bound("torsional")
    settings = CostSettings(sigma2=1e-3)
    z = ph.backend.asarray([[0.03, -0.04]])
    cost = ph.backend.to_numpy(terminal_cost(ph, z, ph.system.task("regulation"), settings))
    expected = 0.05**2 / (2e-3) + math.log(2 * math.pi * 1e-3)  # 2 coordinates: 2/2 log(...)
    np.testing.assert_allclose(cost, [expected], rtol=1e-12)


def test_a_short_training_run_lowers_the_cost() -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    settings = PolicySettings(
        horizon=0.4, batch=8, iters=8, optimizer=OptimizerSettings(lr=0.2, weight_decay=0.0)
    )
    objective = PolicyObjective(controller, ph, task, settings)
    params = controller.init_params(np.random.default_rng(0), ph, task)
    result = train_policy(objective, params)
    z0 = objective.initial_states(100)
    assert objective.evaluate(result.params, z0) < 0.9 * objective.evaluate(params, z0)
    assert len(result.losses) == 8


def test_checkpoints_see_the_parameters_at_their_steps() -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    settings = PolicySettings(horizon=0.2, batch=2, iters=7, checkpoints=3)
    objective = PolicyObjective(controller, ph, task, settings)
    params = controller.init_params(np.random.default_rng(0), ph, task)
    seen: list[tuple[int, float]] = []
    result = train_policy(objective, params, lambda step, p: seen.append((step, p["log_kp"][0])))
    assert [step for step, _ in seen] == [0, 3, 6, 7]  # every 3 steps, and the last
    assert seen[0][1] == params["log_kp"][0] and seen[-1][1] == result.params["log_kp"][0]
    assert len(result.losses) == 7
    with pytest.raises(PhbenchError, match="whole number of steps"):
        PolicySettings(horizon=1.0, dt=0.3)
    with pytest.raises(PhbenchError, match="checkpoints"):
        PolicySettings(checkpoints=-1)


@pytest.mark.parametrize("name", ["oes", "neural"])
def test_training_holds_the_normalisation_constants_fixed(name: str) -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = default_registry().info("controller", name).factory(ControllerSettings())
    settings = PolicySettings(horizon=0.2, batch=4, iters=2, optimizer=OptimizerSettings(lr=0.1))
    params = controller.init_params(np.random.default_rng(0), ph, task)
    result = train_policy(PolicyObjective(controller, ph, task, settings), params)
    assert controller.constants == ("scales",)
    for key, value in params["scales"].items():
        np.testing.assert_array_equal(result.params["scales"][key], value)
    trained = result.params["policy" if name == "neural" else "potential"][-1]["w"]
    assert np.abs(trained).max() > 0  # the zero-initialised last layer did move


def test_input_scales_are_the_spread_of_the_task_initial_states() -> None:
    ph = bound("torsional")
    scales = input_scales(ph, ph.system.task("swingup"))
    # q0 ~ U(-2 pi, 2 pi), qdot0 ~ U(-pi, pi), J = 1: std 4 pi / sqrt 12 and 2 pi / sqrt 12
    np.testing.assert_allclose(scales["q"], [4 * math.pi / math.sqrt(12)], rtol=0.05)
    np.testing.assert_allclose(scales["p"], [2 * math.pi / math.sqrt(12)], rtol=0.05)
    # H ranges from ~0 (hanging, at rest) to ~ the top of V plus the largest kinetic energy
    assert 20.0 < float(scales["energy"]) < 30.0
    assert scales["torque"].shape == (1,)


def test_gain_grid_search_returns_the_best_grid_point() -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    objective = PolicyObjective(controller, ph, task, PolicySettings(horizon=0.2, batch=4))
    template = controller.init_params(np.random.default_rng(0), ph, task)
    best, rows = grid_search(objective, template, GainGrid((3.0, 30.0), (0.5, 8.0), 256))
    assert len(rows) == 4
    chosen = min(rows, key=lambda row: row["loss"])
    np.testing.assert_allclose(np.exp(best["log_kp"]), [chosen["kp"]])
    np.testing.assert_allclose(np.exp(best["log_kd"]), [chosen["kd"]])


def test_the_gain_grid_follows_the_run_and_keeps_the_archived_baselines_grid() -> None:
    archived = grid_for_run(iters=60, batch=64)  # the archive's pd_plus and eb_pbc runs
    assert (len(archived.kp), len(archived.kd), archived.states) == (12, 10, 256)
    np.testing.assert_array_equal(archived.kp, np.geomspace(0.3, 100.0, 12))
    np.testing.assert_array_equal(archived.kd, np.geomspace(0.1, 30.0, 10))
    assert grid_for_run(iters=60, batch=512).states == 256
    smoke = grid_for_run(iters=5, batch=16)
    assert (len(smoke.kp), len(smoke.kd), smoke.states) == (4, 3, 64)
    rollouts = len(smoke.kp) * len(smoke.kd) * smoke.states
    assert rollouts * 40 == 120 * 256  # 40 times fewer grid rollouts than the full grid
    middle = grid_for_run(iters=20, batch=64)  # budget 8 x 20 x 64 = 10240 on 256 states
    assert (len(middle.kp), len(middle.kd)) == (6, 5)


class PartlyDivergingObjective(PolicyObjective):
    """A real objective whose batch cost is never finite and whose first ``lost`` states
    never have a finite cost: a learned model that leaves float range from some states."""

    lost = 3

    def evaluate(self, params, z0):  # type: ignore[no-untyped-def]
        return float("nan")

    def evaluate_states(self, params, z0):  # type: ignore[no-untyped-def]
        costs = super().evaluate_states(params, z0)
        costs[: self.lost] = np.nan
        if np.exp(params["log_kd"][0]) > 1.0:  # a high kd loses one more state
            costs[self.lost] = np.inf
        return costs


def test_without_a_finite_point_the_grid_keeps_the_most_states_then_the_least_cost() -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    objective = PartlyDivergingObjective(controller, ph, task, PolicySettings(horizon=0.2))
    template = controller.init_params(np.random.default_rng(0), ph, task)
    best, rows = grid_search(objective, template, GainGrid((3.0, 30.0), (0.5, 8.0), 256))
    kept = {(row["kp"], row["kd"]): row["states"] for row in rows}
    assert kept == {(3.0, 0.5): 253, (30.0, 0.5): 253, (3.0, 8.0): 252, (30.0, 8.0): 252}
    low_kd = [row for row in rows if row["kd"] == 0.5]
    chosen = min(low_kd, key=lambda row: row["loss"])
    np.testing.assert_allclose(np.exp(best["log_kp"]), [chosen["kp"]])
    np.testing.assert_allclose(np.exp(best["log_kd"]), [0.5])
    # the row's loss is the mean cost over the states it keeps
    costs = PolicyObjective.evaluate_states(
        objective,
        template | {"log_kp": np.log([3.0]), "log_kd": np.log([0.5])},
        sample_initial_states(ph, task, 256, stream(0, "gain_grid")),
    )
    np.testing.assert_allclose(kept_row(rows, 3.0, 0.5)["loss"], costs[3:].mean(), rtol=1e-12)


def kept_row(rows: list[dict[str, float]], kp: float, kd: float) -> dict[str, float]:
    return next(row for row in rows if (row["kp"], row["kd"]) == (kp, kd))


@pytest.mark.parametrize("dissipation", [False, True])
def test_the_state_costs_average_to_the_policy_loss(dissipation: bool) -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = default_registry().info("controller", "oes").factory(ControllerSettings())
    cost = CostSettings(dissipation=dissipation, rho=0.5)
    objective = PolicyObjective(
        controller, ph, task, PolicySettings(horizon=0.3, batch=5, cost=cost)
    )
    params = controller.init_params(np.random.default_rng(1), ph, task)
    z0 = objective.initial_states(0)
    costs = objective.evaluate_states(params, z0)
    assert costs.shape == (5,)
    np.testing.assert_allclose(costs.mean(), objective.evaluate(params, z0), rtol=1e-12)


class OneDivergingStateObjective(PolicyObjective):
    """Every batch's first initial state has a NaN momentum."""

    def initial_states(self, iteration, plant=None):  # type: ignore[no-untyped-def]
        z0 = np.array(self.ph.backend.to_numpy(super().initial_states(iteration, plant)))
        z0[0, -1] = np.nan
        return self.ph.backend.asarray(z0)


def test_drop_nonfinite_trains_on_the_states_whose_loss_is_finite(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    params = controller.init_params(np.random.default_rng(0), ph, task)
    optimizer = OptimizerSettings(lr=0.1, weight_decay=0.0)
    settings = PolicySettings(horizon=0.2, batch=4, iters=3, optimizer=optimizer)
    monkeypatch.setattr(training, "MAX_SKIPPED_IN_A_ROW", 3)
    with pytest.raises(PhbenchError, match="not finite in 3 steps"):
        train_policy(OneDivergingStateObjective(controller, ph, task, settings), params)
    dropping = replace(settings, drop_nonfinite=True)
    result = train_policy(OneDivergingStateObjective(controller, ph, task, dropping), params)
    assert result.dropped == [1, 1, 1] and result.skipped == []
    assert np.isfinite(result.losses).all()
    assert not np.allclose(result.params["log_kp"], params["log_kp"])


def test_pd_plus_with_the_seed_gains_swings_the_torsional_pendulum_up() -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus(kp=12.29, kd=6.30)
    params = controller.init_params(np.random.default_rng(0), ph, task)
    episodes = evaluate_controller(controller, params, ph, task, dt=0.05)  # 200 states, 5 s
    assert len(episodes) == 200
    summary = summarize(episodes)
    assert summary["success_rate"] == 1.0
    assert summary["terminal_error"] < 1e-3
    np.testing.assert_allclose(episodes["mean_abs_u"], episodes["effort_l1"] / 5.0, rtol=1e-12)
    assert (episodes["effort_u2"] > 0).all()


def test_episodes_that_blow_up_are_counted_as_diverged() -> None:
    """pd_plus designed on a plant whose input gain is 1e4 times too small commands 1e4
    times too much torque on the true plant: those episodes are flagged, not successes."""
    plant = bound("planar")
    design = bound("planar", gain=1e-4)
    task = plant.system.task("regulation")
    controller = pd_plus(kp=5.0, kd=2.0)
    params = controller.init_params(np.random.default_rng(0), design, task)
    episodes = evaluate_controller(controller, params, plant, task, model=design, count=8, dt=0.05)
    summary = summarize(episodes)
    assert summary["diverged_rate"] > 0.5
    assert not (episodes["success"] & episodes["diverged"]).any()


def test_randomised_training_runs_each_state_on_its_own_drawn_plant() -> None:
    """``randomize``: a step's states come with plants drawn from the system's distribution
    (reproducibly, inside the bounds), their momenta from their own plant's M; the loss of
    the batch is the mean of each state's loss on its own plant, u computed on the model."""
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    params = controller.init_params(np.random.default_rng(0), ph, task)
    settings = PolicySettings(horizon=0.4, batch=4, iters=2, randomize=True, seed=3)
    objective = PolicyObjective(controller, ph, task, settings)
    z0, plants = objective.step_batch(5)
    again, same = objective.step_batch(5)
    assert all(np.array_equal(same[key], plants[key]) for key in plants)
    assert np.array_equal(again, z0)
    backend = ph.backend
    values = {key: backend.to_numpy(value) for key, value in plants.items()}
    for key, parameter in ph.system.parameters.items():
        if parameter.has_distribution:
            assert np.all((values[key] >= parameter.low) & (values[key] <= parameter.high))
            assert len(set(values[key])) == 4
    batch = float(backend.to_numpy(objective.loss(backend.parameters(params), z0, plants)))
    alone = []
    for k in range(4):
        plant = {key: value[k : k + 1] for key, value in plants.items()}
        one = objective.loss(backend.parameters(params), z0[k : k + 1], plant)
        alone.append(float(backend.to_numpy(one)))
        system = default_registry().system(
            "torsional", **{key: float(values[key][k]) for key in values}
        )
        own = PortHamiltonian(system, backend)
        np.testing.assert_allclose(
            backend.to_numpy(own.velocity(z0[k : k + 1])),
            backend.to_numpy(ph.velocity(z0[k : k + 1])) * ph.system.inertia / system.inertia,
            rtol=1e-12,
        )
    np.testing.assert_allclose(batch, np.mean(alone), rtol=1e-10)
    assert (
        abs(batch - float(backend.to_numpy(objective.loss(backend.parameters(params), z0)))) > 1e-9
    )
    assert len(train_policy(objective, params).losses) == 2


class NanGradientObjective(PolicyObjective):
    """The policy cost plus sqrt(|0 * log_kp|): the same loss, a NaN gradient on the steps
    listed in ``poisoned`` (0-based)."""

    poisoned: frozenset[int] = frozenset()

    def step_batch(self, iteration: int) -> tuple[object, ...]:
        return (*super().step_batch(iteration), 0.0 if iteration in self.poisoned else 1.0)

    def loss(self, params, z0, scale=1.0):  # type: ignore[no-untyped-def, override]
        xp = self.ph.xp
        return super().loss(params, z0) + 1e-3 * xp.sqrt(xp.abs(scale * params["log_kp"][0]))


class NanRowObjective(PolicyObjective):
    """Domain-randomised policy cost plus mean_b sqrt(|s_b log_kp|), s_b = 0 (a NaN
    gradient) for the first ``poisoned[step]`` states of a step."""

    poisoned: dict[int, int] = {}

    def step_batch(self, iteration: int) -> tuple[object, ...]:
        scales = np.ones(self.settings.batch)
        scales[: self.poisoned.get(iteration, 0)] = 0.0
        return (*super().step_batch(iteration), self.ph.backend.asarray(scales))

    def loss(self, params, z0, plants=None, scales=None):  # type: ignore[no-untyped-def, override]
        xp = self.ph.xp
        penalty = xp.mean(xp.sqrt(xp.abs(scales * params["log_kp"][0])))
        return super().loss(params, z0, plants) + 1e-3 * penalty


def test_policy_steps_with_a_nan_gradient_are_skipped_and_ten_in_a_row_stop_training() -> None:
    ph = bound("torsional")
    task = ph.system.task("swingup")
    controller = pd_plus()
    params = {"log_kp": np.array([0.3]), "log_kd": np.array([0.2])}
    settings = PolicySettings(horizon=0.2, batch=4, iters=14)
    objective = NanGradientObjective(controller, ph, task, settings)
    objective.poisoned = frozenset({1, 4, 5})
    trained = train_policy(objective, params)
    assert trained.skipped == [2, 5, 6] and len(trained.losses) == 14
    assert np.isfinite(trained.losses).all()
    objective.poisoned = frozenset(range(3, 14))
    with pytest.raises(PhbenchError, match="not finite in 10 steps in a row \\(steps 4-13"):
        train_policy(objective, params)


@pytest.mark.parametrize("backend_name", ["torch", "jax"])
def test_randomised_training_drops_the_states_with_a_nan_gradient(backend_name: str) -> None:
    """A step with NaN rows steps on the others; only an all-NaN step is skipped."""
    registry = default_registry()
    ph = PortHamiltonian(registry.system("torsional"), registry.backend(backend_name))
    task = ph.system.task("swingup")
    params = {"log_kp": np.array([0.3]), "log_kd": np.array([0.2])}
    settings = PolicySettings(horizon=0.2, batch=4, iters=4, randomize=True)
    objective = NanRowObjective(pd_plus(), ph, task, settings)
    objective.poisoned = {1: 1, 2: 3, 3: 4}
    trained = train_policy(objective, params)
    assert trained.dropped == [0, 1, 3, 4] and trained.skipped == [4]
    assert np.isfinite(trained.losses).all()
    curve = curve_rows(1, "phi", trained.losses, trained.skipped, trained.dropped)
    assert curve["dropped_rows"].tolist() == [0, 1, 3, 4]
    assert curve["skipped"].tolist() == [False, False, False, True]
