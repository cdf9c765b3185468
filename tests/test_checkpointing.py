"""Training rollouts through checkpointed segments of rk4 steps (option ``checkpoint_steps``).

Backpropagation through a rollout by segments of S steps, each recomputed in the backward
pass, gives the gradients of plain backpropagation (relative 1e-9 in float64) on both
backends, for an S that divides the step count and one that leaves a shorter last segment.
On torch each step's field is evaluated twice (the forward pass, the recomputation), not
again at every gradient the field takes inside itself. The option is read only under rk4
without the adjoint (elsewhere ``unused_options`` says why and a sweep refuses it in one
line), enters a run's spec only when set, and a backend without the trait
``supports_checkpoint_steps`` is refused at validation; one whose ``odeint`` does not know
the keyword still trains without it.
"""

from __future__ import annotations

import copy
import functools
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from cli_runner import run_cli
from in_process_plugins import registered
from phbench_plugins.backends.torch_backend import TorchBackend

from phbench import PortHamiltonian, default_registry, hookimpl, tree_leaves, tree_map
from phbench.controller import ControllerSettings, split_constants
from phbench.errors import PhbenchError
from phbench.experiments.colearn import ColearnOptions
from phbench.experiments.policy import PolicyOptions
from phbench.policy.training import PolicyObjective, PolicySettings, train_policy
from phbench.sweep.config import parse_config
from phbench.sweep.expand import expand

#: 0.12 s in steps of 0.02 s: 6 rk4 steps; S = 3 divides them, S = 4 leaves 4 + 2
HORIZON = 0.12
#: the controller per backend: oes (networks, a gradient of V* inside the field) on torch;
#: pd_plus on jax, whose three compiled gradients would take a minute with oes
CONTROLLERS = {"torch": "oes", "jax": "pd_plus"}


def objective(backend: str, checkpoint_steps: int | None) -> PolicyObjective:
    """The swing-up training loss of the torsional pendulum on ``backend`` (float64)."""
    registry = default_registry()
    ph = PortHamiltonian(registry.system("torsional"), registry.backend(backend))
    factory = registry.info("controller", CONTROLLERS[backend]).factory
    controller = factory(ControllerSettings(hidden=4, time_horizon=HORIZON))
    settings = PolicySettings(horizon=HORIZON, batch=3, checkpoint_steps=checkpoint_steps)
    return PolicyObjective(controller, ph, ph.system.task("swingup"), settings)


def parameters(loss: PolicyObjective) -> Any:
    """Initial parameters moved off their initialisation (whose last layers are zero), so
    that every parameter has a gradient."""
    task, ph = loss.task, loss.ph
    params = loss.controller.init_params(np.random.default_rng(0), ph, task)
    rng = np.random.default_rng(1)
    return tree_map(lambda leaf: np.asarray(leaf) + 0.1 * rng.normal(size=np.shape(leaf)), params)


def loss_and_gradient(loss: PolicyObjective, params: Any) -> tuple[float, np.ndarray]:
    """L_u on the batch of step 0 and its gradient with respect to the trainable parameters
    (the controller's constants held fixed, as in training), flattened into one vector, by
    the backend's own autodiff."""
    backend = loss.ph.backend
    z0 = loss.initial_states(0)
    trainable, constants = split_constants(loss.controller, params)
    fixed = tree_map(backend.asarray, constants)

    def value_of(tree: Any) -> Any:
        return loss.loss({**tree, **fixed}, z0)

    if backend.name == "jax":
        import jax

        value, gradient = jax.jit(jax.value_and_grad(value_of))(
            tree_map(backend.asarray, trainable)
        )
        leaves = [np.asarray(leaf) for leaf in tree_leaves(gradient)]
        return float(value), np.concatenate([leaf.ravel() for leaf in leaves])
    leaves = backend.parameters(trainable)
    value = value_of(leaves)
    value.backward()
    value = value.detach()
    grads = [  # None: a parameter the loss does not see (V*'s output bias, under grad V*)
        np.zeros(leaf.shape) if leaf.grad is None else backend.to_numpy(leaf.grad)
        for leaf in tree_leaves(leaves)
    ]
    return float(value), np.concatenate([grad.ravel() for grad in grads])


@functools.cache
def plain(backend: str) -> tuple[float, np.ndarray]:
    """Plain backpropagation's loss and gradient on ``backend`` (computed once)."""
    reference = objective(backend, None)
    return loss_and_gradient(reference, parameters(reference))


#: (backend, steps per segment) over the 6 rk4 steps of ``HORIZON``: 3 divides them, 4
#: leaves a shorter last segment (jax checks that case only: each case is a compile)
SEGMENTS = [("torch", 3), ("torch", 4), ("jax", 4)]


@pytest.mark.parametrize(("backend", "steps"), SEGMENTS)
def test_checkpointed_gradients_equal_backpropagation(backend: str, steps: int) -> None:
    value, gradient = plain(backend)
    checkpointed = objective(backend, steps)
    segmented_value, segmented = loss_and_gradient(checkpointed, parameters(checkpointed))
    assert np.count_nonzero(gradient) >= gradient.size - 1  # all but V*'s output bias
    assert segmented_value == pytest.approx(value, rel=1e-12)
    scale = np.abs(gradient).max()
    np.testing.assert_allclose(segmented, gradient, rtol=1e-9, atol=1e-9 * scale)


def field_evaluations(checkpoint_steps: int | None) -> int:
    """How many times one loss and gradient on torch evaluate the closed-loop field."""
    loss = objective("torch", checkpoint_steps)
    calls = 0
    closed_loop = loss.closed_loop

    def counted(*args: Any) -> Any:
        nonlocal calls
        calls += 1
        return closed_loop(*args)

    loss.closed_loop = counted  # type: ignore[method-assign]
    loss_and_gradient(loss, parameters(loss))
    return calls


def test_a_checkpointed_torch_rollout_evaluates_each_step_twice() -> None:
    """Once in the forward pass, once more when the backward pass recomputes its segment:
    the gradients taken inside the field (grad H, grad V*) recompute nothing."""
    plain = field_evaluations(None)
    assert plain == 4 * round(HORIZON / 0.02)  # four stages per rk4 step
    assert field_evaluations(4) == 2 * plain


def test_torch_takes_a_field_gradient_of_a_view_without_a_graph() -> None:
    """Under no_grad (the forward pass of a checkpointed segment), a view of a state that
    requires grad has requires_grad set but no history: grad differentiates a copy."""
    import torch

    backend = default_registry().backend("torch")
    state = backend.asarray([[1.0, 2.0]]).requires_grad_(True) * 1.0
    with torch.no_grad():
        gradient = backend.grad(lambda q: backend.xp.sum(q**2, axis=-1), state[:, :1])
    np.testing.assert_allclose(backend.to_numpy(gradient), [[2.0]])


def test_checkpointed_training_takes_the_same_steps() -> None:
    """Three optimizer steps on torch: the losses and the trained parameters are those of
    plain backpropagation."""
    results = []
    for steps in (None, 4):
        loss = objective("torch", steps)
        settings = replace(loss.settings, iters=3)
        loss = PolicyObjective(loss.controller, loss.ph, loss.task, settings)
        results.append(train_policy(loss, parameters(loss)))
    plain, checkpointed = results
    np.testing.assert_allclose(checkpointed.losses, plain.losses, rtol=1e-12)
    for ours, theirs in zip(
        tree_leaves(checkpointed.params), tree_leaves(plain.params), strict=True
    ):
        np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"checkpoint_steps": 0}, "checkpoint_steps must be at least 1, got 0"),
        ({"checkpoint_steps": 2.5}, "checkpoint_steps must be an integer, got 2.5"),
        (
            {"checkpoint_steps": 5, "method": "dopri5"},
            "checkpoint_steps segments rk4's fixed steps; method 'dopri5' chooses its own",
        ),
        (
            {"checkpoint_steps": 5, "adjoint": True},
            "checkpoint_steps recomputes the steps backpropagation stores; the adjoint stores none",
        ),
    ],
)
def test_the_settings_and_the_backends_refuse_what_cannot_be_checkpointed(
    settings: dict[str, Any], message: str
) -> None:
    with pytest.raises(PhbenchError) as error:
        PolicySettings(**settings)
    assert str(error.value) == message
    backend = default_registry().backend("torch")
    z0 = backend.asarray([[1.0]])
    with pytest.raises(PhbenchError) as error:
        backend.odeint(lambda t, z, args: -z, z0, [0.0, 0.1, 0.2], **settings)
    assert str(error.value) == message


@pytest.mark.parametrize(
    ("solver", "why"),
    [
        ({"method": "dopri5"}, "method 'dopri5' has no fixed steps to checkpoint (rk4 has)"),
        ({"adjoint": True}, "the adjoint stores no steps to checkpoint (backpropagation does)"),
    ],
)
def test_unused_options_names_checkpoint_steps_where_nothing_is_stored(
    solver: dict[str, Any], why: str
) -> None:
    for model in (PolicyOptions, ColearnOptions):
        options = model.model_validate({"controller": "oes", "checkpoint_steps": 5, **solver})
        assert options.unused_options()["checkpoint_steps"] == why
        assert options.policy_settings(seed=0).checkpoint_steps is None
    read = PolicyOptions.model_validate({"controller": "oes", "checkpoint_steps": 5})
    assert "checkpoint_steps" not in read.unused_options()
    assert read.policy_settings(seed=0).checkpoint_steps == 5


CONFIG: dict[str, Any] = {
    "name": "checkpointed",
    "experiment": {"kind": "policy"},
    "base": {
        "system": {"name": "torsional"},
        "task": "swingup",
        "backend": {"name": "torch", "dtype": "float64"},
        "options": {"controller": "oes", "iters": 1, "batch": 2, "horizon": 0.1},
    },
}


def only_run(**options: Any) -> Any:
    config = copy.deepcopy(CONFIG)
    config["base"]["options"] |= options
    [run] = expand(parse_config(config, "test.yaml"), "test.yaml")
    return run


def test_checkpoint_steps_enters_the_spec_only_when_set() -> None:
    plain = only_run()
    assert "checkpoint_steps" not in plain.spec["experiment"]["options"]
    assert only_run(checkpoint_steps=None).run_id == plain.run_id
    checkpointed = only_run(checkpoint_steps=2)
    assert checkpointed.spec["experiment"]["options"]["checkpoint_steps"] == 2
    assert checkpointed.run_id != plain.run_id


def write_config(tmp_path: Path, **changes: Any) -> str:
    config = copy.deepcopy(CONFIG)
    config["base"]["options"] |= changes.pop("options", {})
    config["base"] |= changes
    path = tmp_path / "checkpointed.yaml"
    path.write_text(yaml.safe_dump(config))
    return str(path)


def test_checkpoint_steps_with_the_adjoint_is_one_line(tmp_path: Path) -> None:
    path = write_config(tmp_path, options={"checkpoint_steps": 2, "adjoint": True})
    result = run_cli("validate", path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [
        f"error: {path}: base.options.checkpoint_steps: no run of this sweep reads it: the "
        "adjoint stores no steps to checkpoint (backpropagation does)"
    ]


class PlainBackend(TorchBackend):
    """torch, as a backend without the trait: its ``odeint`` has no ``checkpoint_steps``
    (the signature of a backend written before the keyword existed)."""

    name = "plain_torch"
    supports_checkpoint_steps = False

    def odeint(  # type: ignore[override]
        self,
        f: Any,
        z0: Any,
        ts: Any,
        *,
        args: Any = None,
        method: Any = "rk4",
        rtol: float = 1e-7,
        atol: float = 1e-9,
        adjoint: bool = False,
    ) -> Any:
        return super().odeint(
            f, z0, ts, args=args, method=method, rtol=rtol, atol=atol, adjoint=adjoint
        )


@hookimpl
def phbench_backends() -> list[type[TorchBackend]]:
    return [PlainBackend]


def test_a_backend_without_the_trait_is_refused_at_validation(tmp_path: Path) -> None:
    backend = {"name": "plain_torch", "dtype": "float64"}
    path = write_config(tmp_path, backend=backend, options={"checkpoint_steps": 2})
    with registered(sys.modules[__name__], "plain-torch-test"):
        result = run_cli("validate", path)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [
        f"error: {path}: base.options.checkpoint_steps: backend 'plain_torch' does not "
        "support checkpoint_steps; leave it unset"
    ]


def test_a_backend_without_the_keyword_still_trains() -> None:
    """Without ``checkpoint_steps`` the training rollouts never pass the keyword; with it,
    the objective refuses the backend before anything runs."""
    loss = objective("torch", None)
    ph = PortHamiltonian(loss.ph.system, PlainBackend())
    settings = PolicySettings(horizon=HORIZON, batch=2, iters=2)
    result = train_policy(
        PolicyObjective(loss.controller, ph, loss.task, settings), parameters(loss)
    )
    assert len(result.losses) == 2 and np.isfinite(result.losses).all()
    with pytest.raises(PhbenchError, match="backend 'plain_torch' does not support"):
        PolicyObjective(loss.controller, ph, loss.task, PolicySettings(checkpoint_steps=3))
