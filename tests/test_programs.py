"""Plant parameters as traced data: one compiled program per structure, batches of plants.

A plant program (``phbench.programs``) takes the plant's parameter values as arguments, so
plants that differ only in their values share one compiled rollout; a batch of plants (one
parameter array entry per state) runs state b on plant b in one call.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from phbench import programs
from phbench.backend import time_grid
from phbench.core import PortHamiltonian
from phbench.experiments.simulate import SimulateOptions, run_simulate
from phbench.registry import default_registry
from phbench.simulate import constant_input_rollout, sample_initial_states, trajectory_table

TS = time_grid(0.5, 0.01)


def compile_events() -> list[str]:
    """The XLA compiles from now on: a list that a JAX event listener appends to."""
    import jax

    compiles: list[str] = []

    def heard(event: str, duration: float, **kwargs: Any) -> None:
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append(event)

    jax.monitoring.register_event_duration_secs_listener(heard)
    return compiles


def _rollout(ph: PortHamiltonian, z0: Any, u: Any) -> np.ndarray:
    with ph.backend.no_graph():
        return ph.backend.to_numpy(constant_input_rollout(ph, TS)(z0, u))


def test_plants_of_one_class_share_one_compiled_rollout() -> None:
    """Two masses: the same program object, one XLA compile, and each plant's own rollout
    (equal to a program built afresh for it)."""
    registry = default_registry()
    backend = registry.backend("jax", dtype="float64")
    light = PortHamiltonian(registry.system("planar", mass=0.5), backend)
    heavy = PortHamiltonian(registry.system("planar", mass=1.7), backend)
    z0 = backend.asarray([[0.3, 0.1], [-1.0, 0.4]])
    u = backend.asarray([[0.2], [-0.5]])
    programs.clear()
    _rollout(light, z0, u)  # compiles the program (and any eager operation's kernels)
    compiles = compile_events()
    shared = _rollout(heavy, z0, u)
    assert compiles == []
    assert constant_input_rollout(light, TS).func is constant_input_rollout(heavy, TS).func
    programs.clear()
    fresh = _rollout(heavy, z0, u)
    assert len(compiles) == 1
    np.testing.assert_allclose(shared, fresh, rtol=0, atol=1e-14)
    assert np.abs(shared - _rollout(light, z0, u)).max() > 1e-3  # the mass is not a constant


@pytest.mark.parametrize("system_name", ["planar", "two_link"])
def test_a_batch_of_plants_equals_each_plant_alone(backend_name: str, system_name: str) -> None:
    """State b on plant b: the batched rollout and its trajectory table (H, qdot) match
    every plant rolled out alone, on both backends."""
    registry = default_registry()
    backend = registry.backend(backend_name, dtype="float64")
    system = registry.system(system_name)
    rng = np.random.default_rng(3)
    draws = [type(system).sample_parameters(rng) for _ in range(4)]
    batch = PortHamiltonian(programs.plant_batch(system, draws, backend), backend)
    z0 = sample_initial_states(batch, system.task("swingup"), len(draws), 2)
    u = backend.asarray(np.full((len(draws), system.m), 0.4))
    together = _rollout(batch, z0, u)
    table = trajectory_table(batch, TS, backend.asarray(together), u)
    for index, draw in enumerate(draws):
        alone = PortHamiltonian(registry.system(system_name, **draw), backend)
        one = _rollout(alone, z0[index : index + 1], u[index : index + 1])
        np.testing.assert_allclose(together[:, index], one[:, 0], rtol=0, atol=1e-12)
        energy = alone.backend.to_numpy(alone.hamiltonian(backend.asarray(one[:, 0])))
        rows = table[table["trajectory"] == index]
        np.testing.assert_allclose(rows["H"].to_numpy(), energy, rtol=1e-12, atol=1e-12)


def test_simulate_runs_every_state_on_its_own_sampled_plant() -> None:
    """``plants: sampled`` draws one plant per initial state inside the system's bounds,
    reproducibly from the run's seed, and records it; the default option stays out of the
    run spec (old run ids stay valid)."""
    spec = {
        "system": {"name": "two_link", "parameters": {}},
        "task": "swingup",
        "backend": {"name": "jax", "dtype": "float64", "device": "cpu"},
        "experiment": {
            "kind": "simulate",
            "options": {"batch": 5, "horizon": 0.2, "plants": "sampled"},
        },
        "seed": 4,
    }
    first = run_simulate(spec).tables["episodes"]
    again = run_simulate(spec).tables["episodes"]
    system = default_registry().system("two_link")
    for key, parameter in system.parameters.items():
        column = first[f"plant_{key}"]
        if parameter.has_distribution:
            assert column.between(parameter.low, parameter.high).all() and column.nunique() == 5
        else:
            assert (column == parameter.default).all()
    assert first.equals(again)
    assert "plants" not in SimulateOptions().spec_options()
    assert SimulateOptions(plants="sampled").spec_options()["plants"] == "sampled"


def test_parameter_gradients_agree_between_adjoint_and_backprop() -> None:
    """The traced parameter values are differentiable inputs of a plant program: d/d(mass)
    of sum z_T^2 by the continuous adjoint matches backpropagation (JAX, rk4)."""
    import jax

    registry = default_registry()
    backend = registry.backend("jax", dtype="float64")
    plant = PortHamiltonian(registry.system("torsional"), backend)
    z0 = backend.asarray([[0.4, -0.2], [1.0, 0.3]])
    u = backend.asarray([[0.1], [-0.2]])
    values = programs.parameter_values(plant.system, backend)

    def mass_gradient(adjoint: bool) -> float:
        program = constant_input_rollout(plant, TS, adjoint=adjoint).func

        def loss(mass: Any) -> Any:
            return (program(values | {"mass": mass}, z0, u)[-1] ** 2).sum()

        return float(jax.grad(loss)(values["mass"]))

    direct, adjoint = mass_gradient(False), mass_gradient(True)
    assert abs(direct) > 1e-3
    assert abs(adjoint - direct) <= 1e-6 * abs(direct)


def test_learned_models_of_one_architecture_share_their_record_programs() -> None:
    """Two NeuralPH models with different weights: one compiled replay step and one
    compiled derivative loss (the weights are traced), each model's own numbers."""

    from phbench_plugins.models.neural_ph import NeuralPH, NeuralPHSettings, init_params

    from phbench.models.data import step_excitation
    from phbench.policy.records import model_errors

    registry = default_registry()
    backend = registry.backend("jax", dtype="float64")
    system = registry.system("torsional")
    plant = PortHamiltonian(system, backend)
    data = step_excitation(plant, system.task("swingup"), 2, horizon=0.05)
    settings = NeuralPHSettings(
        mass_hidden=(8,), potential_hidden=(8,), input_hidden=(8,), damping_hidden=(8,)
    )
    first, second = (
        PortHamiltonian(NeuralPH(system, settings, init_params(system, settings, seed)), backend)
        for seed in (0, 1)
    )
    programs.clear()
    before = model_errors(first, data)
    compiles = compile_events()
    errors = model_errors(second, data)
    assert compiles == []
    assert errors["derivative_error"] != before["derivative_error"]
    programs.clear()
    assert model_errors(second, data) == pytest.approx(errors, rel=1e-12)
    assert len(compiles) >= 2  # built afresh: the replay step and the loss compile again
