"""Parameter groups of ``OptimizerSettings``: the leaves under a top-level key train at the
group's learning rate lr_g, scheduled as lr_g lr_k / lr, on both backends.

Adam's step is lr_k m_hat / (sqrt(v_hat) + eps); with a constant gradient g it is
lr_k g / (|g| + eps), so a linear loss with |g| = 1e6 moves every coordinate by its learning
rate (to 1e-14) and shows the schedule of each group step by step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from phbench import PhbenchError, default_registry
from phbench.nn import flatten_tree
from phbench.optim import OptimizerSettings

BACKENDS = ["torch", "jax"]
BETA1, BETA2, EPS = 0.9, 0.999, 1e-8


def cosine(settings: OptimizerSettings, step: int) -> float:
    """lr_k of the module docstring of ``phbench.optim``, k clamped to ``steps``."""
    assert settings.steps is not None
    k = min(step, settings.steps)
    return (
        settings.final_lr
        + (settings.lr - settings.final_lr) * (1 + math.cos(math.pi * k / settings.steps)) / 2
    )


def train(
    backend_name: str,
    loss_of: Callable[[Any], Callable[..., Any]],
    start: dict[str, Any],
    settings: OptimizerSettings,
    steps: int,
) -> list[dict[str, np.ndarray]]:
    """The parameters before and after each of ``steps`` steps of ``loss_of(xp)``, as
    ``flatten_tree`` copies ({"net/w": array})."""
    backend = default_registry().backend(backend_name, dtype="float64")
    optimizer = backend.optimizer(loss_of(backend.xp), backend.parameters(start), settings)

    def snapshot() -> dict[str, np.ndarray]:  # torch steps its tensors in place
        flat = flatten_tree(backend.parameters_to_numpy(optimizer.params))
        return {path: value.copy() for path, value in flat.items()}

    path = [snapshot()]
    for _ in range(steps):
        optimizer.step()
        path.append(snapshot())
    return path


QUADRATIC_START = {"net": np.array([0.5, -1.0, 2.0]), "scalar": np.array([0.0, 3.0])}
NET_TARGET, SCALAR_TARGET = np.array([1.0, 1.0, -1.0]), np.array([2.0, -2.0])


def quadratic(xp):  # type: ignore[no-untyped-def]
    def loss(params):  # type: ignore[no-untyped-def]
        weights, net_target = xp.asarray([1.0, 2.0, 3.0]), xp.asarray(NET_TARGET)
        net = xp.sum(weights * (params["net"] - net_target) ** 2)
        return net + xp.sum((params["scalar"] - xp.asarray(SCALAR_TARGET)) ** 2)

    return loss


def quadratic_gradient(params: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {
        "net": 2 * np.array([1.0, 2.0, 3.0]) * (params["net"] - NET_TARGET),
        "scalar": 2 * (params["scalar"] - SCALAR_TARGET),
    }


def numpy_adam(start: dict, rates: dict[str, float], steps: int) -> dict[str, np.ndarray]:
    """Adam without weight decay on the quadratic loss, leaf ``key`` at rate ``rates[key]``."""
    params = {key: value.copy() for key, value in start.items()}
    first = {key: np.zeros_like(value) for key, value in start.items()}
    second = {key: np.zeros_like(value) for key, value in start.items()}
    for t in range(1, steps + 1):
        gradient = quadratic_gradient(params)
        for key, g in gradient.items():
            first[key] = BETA1 * first[key] + (1 - BETA1) * g
            second[key] = BETA2 * second[key] + (1 - BETA2) * g**2
            m_hat, v_hat = first[key] / (1 - BETA1**t), second[key] / (1 - BETA2**t)
            params[key] = params[key] - rates[key] * m_hat / (np.sqrt(v_hat) + EPS)
    return params


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_each_group_takes_adam_steps_at_its_own_rate(backend_name: str) -> None:
    settings = OptimizerSettings(lr=1e-3, weight_decay=0.0, groups=(("scalar", 0.1),))
    path = train(backend_name, quadratic, QUADRATIC_START, settings, steps=3)
    # the first step moves every coordinate by its rate against the gradient's sign
    gradient = quadratic_gradient(QUADRATIC_START)
    for key, rate in (("net", 1e-3), ("scalar", 0.1)):
        expected = QUADRATIC_START[key] - rate * np.sign(gradient[key])
        np.testing.assert_allclose(path[1][key], expected, rtol=1e-7)
    expected = numpy_adam(QUADRATIC_START, {"net": 1e-3, "scalar": 0.1}, steps=3)
    for key in QUADRATIC_START:
        np.testing.assert_allclose(path[3][key], expected[key], rtol=1e-12)


def linear(xp):  # type: ignore[no-untyped-def]
    """sum(1e6 x) over every leaf: Adam moves each coordinate by -lr_k / (1 + 1e-14)."""

    def loss(params):  # type: ignore[no-untyped-def]
        return 1e6 * (xp.sum(params["net"]) + xp.sum(params["scalar"]))

    return loss


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_every_group_follows_the_cosine_in_proportion(backend_name: str) -> None:
    settings = OptimizerSettings(
        lr=1e-3, weight_decay=0.0, steps=10, final_lr=1e-5, groups=(("scalar", 0.1),)
    )
    start = {"net": np.zeros(2), "scalar": np.zeros(1)}
    path = train(backend_name, linear, start, settings, steps=14)  # 4 past the schedule
    for k in range(14):
        for key, rate in (("net", 1e-3), ("scalar", 0.1)):
            moved = path[k][key] - path[k + 1][key]
            expected = rate * cosine(settings, k) / settings.lr
            assert settings.learning_rate(k, key) == pytest.approx(expected, rel=1e-14)
            np.testing.assert_allclose(moved, expected, rtol=1e-10)
    # the group ends at lr_g final_lr / lr
    assert settings.learning_rate(10, "scalar") == pytest.approx(1e-3, rel=1e-14)


def test_torch_schedule_without_groups_is_the_cosine_annealing_it_replaced() -> None:
    import torch

    settings = OptimizerSettings(lr=1e-3, weight_decay=0.0, steps=25, final_lr=1e-6)
    backend = default_registry().backend("torch", dtype="float64")
    start = backend.parameters({"net": np.zeros(2), "scalar": np.zeros(1)})
    optimizer = backend.optimizer(linear(backend.xp), start, settings)
    reference = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=settings.lr)
    annealing = torch.optim.lr_scheduler.CosineAnnealingLR(
        reference, T_max=settings.steps, eta_min=settings.final_lr
    )
    for k in range(settings.steps + 1):
        # the torch optimizer's own groups: its rates are not visible otherwise
        (rate,) = [group["lr"] for group in optimizer._optimizer.param_groups]
        assert rate == pytest.approx(cosine(settings, k), rel=1e-12, abs=0)
        assert rate == pytest.approx(reference.param_groups[0]["lr"], rel=1e-12, abs=0)
        optimizer.step()
        reference.step()
        annealing.step()


NESTED_START = {
    "net": {"w": np.array([[0.3, -0.2], [0.1, 0.4]]), "layers": [np.array([0.5, -0.5])]},
    "scalar": np.array([0.7]),
    "gain": np.array([1.5, -0.3]),
}


def coupled(xp):  # type: ignore[no-untyped-def]
    """A loss coupling every leaf, with a gradient norm well above the clipping norm."""

    def loss(params):  # type: ignore[no-untyped-def]
        hidden = xp.tanh(params["net"]["w"] @ params["net"]["layers"][0])
        fit = xp.sum((hidden * params["gain"] - xp.asarray([1.0, -2.0])) ** 2)
        return fit + 3.0 * (params["scalar"][0] - 12.0) ** 2 + xp.sum(params["gain"] ** 4)

    return loss


def test_both_backends_train_the_groups_alike() -> None:
    """Adam only: torch's RAdam adds eps to sqrt(v) rather than to sqrt(v_hat) as optax
    does, a difference of 1e-7 after 20 steps whatever the groups."""
    settings = OptimizerSettings(
        lr=1e-2,
        weight_decay=1e-2,
        steps=15,
        final_lr=1e-4,
        clip=0.5,
        groups=(("scalar", 0.3), ("gain", 3e-3)),
    )
    torch_path = train("torch", coupled, NESTED_START, settings, steps=20)
    jax_path = train("jax", coupled, NESTED_START, settings, steps=20)
    for key, value in torch_path[-1].items():
        np.testing.assert_allclose(value, jax_path[-1][key], rtol=1e-10, atol=1e-14)
        assert not np.allclose(value, torch_path[0][key])


@pytest.mark.parametrize(
    ("groups", "named"),
    [
        ((("scalar", 0.0),), "0.0"),
        ((("scalar", -0.1),), "-0.1"),
        ((("scalar", 0.1), ("scalar", 0.2)), "'scalar'"),
    ],
)
def test_a_bad_group_is_refused_by_name(groups: tuple, named: str) -> None:
    with pytest.raises(PhbenchError, match=named) as error:
        OptimizerSettings(groups=groups)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_a_group_key_not_in_the_parameters_is_refused(backend_name: str) -> None:
    settings = OptimizerSettings(groups=(("scalr", 0.1),))
    with pytest.raises(PhbenchError, match="'scalr'"):
        train(backend_name, quadratic, QUADRATIC_START, settings, steps=0)


def test_lr_of_a_key() -> None:
    settings = OptimizerSettings(lr=1e-3, groups=(("scalar", 0.1),))
    assert settings.lr_of("scalar") == 0.1
    assert settings.lr_of("net") == 1e-3
    assert settings.learning_rate(7, "scalar") == 0.1  # no schedule: constant


def gain_loss(xp):  # type: ignore[no-untyped-def]
    def loss(params):  # type: ignore[no-untyped-def]
        return xp.sum((params["gain"] - 12.0) ** 2) + xp.sum(params["net"] ** 2)

    return loss


@pytest.mark.parametrize("backend_name", BACKENDS)
def test_a_gain_far_from_its_start_needs_a_group_of_its_own(backend_name: str) -> None:
    """A gain that must go from 0 to 12 moves by about its learning rate a step: at lr 3e-3
    it stays near 0.3 after 200 steps, in a group at 0.25 it gets there. (Adam moves by at
    most about sum_k lr_k, 0.505 lr_g over a cosine to lr_g / 100: lr_g = 0.1 would stop
    near 8.3.)"""
    start = {"net": np.array([0.5, -0.5]), "gain": np.array([0.0])}
    plain = OptimizerSettings(lr=3e-3, weight_decay=0.0, steps=200, final_lr=3e-5)
    grouped = OptimizerSettings(
        lr=3e-3, weight_decay=0.0, steps=200, final_lr=3e-5, groups=(("gain", 0.25),)
    )
    stuck = train(backend_name, gain_loss, start, plain, steps=200)[-1]["gain"][0]
    reached = train(backend_name, gain_loss, start, grouped, steps=200)[-1]["gain"][0]
    assert stuck < 1.0
    assert reached == pytest.approx(12.0, rel=0.05)
