"""A JAX optimizer step split over CPU devices is the step on one device.

The steps run in one fresh interpreter with 3 CPU devices (the number of CPU devices is
fixed when JAX starts; a backend of N shards uses the first N, one of 1 shard no split):
``STEPS`` lists every (shards, rows, rows with a NaN gradient) the tests compare, computed
once for the module.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(importlib.util.find_spec("jax") is None, reason="needs jax")

SCRIPT = """
import json, sys
import numpy as np
from phbench import default_registry
from phbench.optim import OptimizerSettings

registry = default_registry()
registry.backend("jax", dtype="float64", shards=3)  # before anything starts jax: 3 devices
rng = np.random.default_rng(0)
data_x, data_y = rng.normal(size=(7, 3)), rng.normal(size=(7,))


def steps(shards, rows, nan_rows):
    backend = registry.backend("jax", dtype="float64", shards=shards)
    xp = backend.xp
    x, y = data_x[rows], data_y[rows]
    s = backend.asarray([0.0 if row in nan_rows else 1.0 for row in rows])
    x, y = backend.asarray(x), backend.asarray(y)
    params = backend.parameters({"w": np.ones(3), "b": np.zeros(1)})

    def loss(p, x, y, s):  # a mean over the rows, which 2 or 3 shards split unevenly
        fit = (xp.tanh(x @ p["w"]) + p["b"][0] - y) ** 2
        return xp.mean(fit + xp.sqrt(xp.abs(s * p["w"][0])))  # s = 0: a NaN gradient

    optimizer = backend.optimizer(
        loss, params, OptimizerSettings(lr=0.1, clip=1.0), drop_rows=bool(nan_rows)
    )
    losses = [optimizer.step(x, y, s) for _ in range(3)]
    final = backend.parameters_to_numpy(optimizer.params)
    return {"losses": losses, "w": final["w"].tolist(), "b": final["b"].tolist(),
            "dropped": optimizer.dropped}


cases = json.loads(sys.argv[1])
print(json.dumps([steps(*case) for case in cases]))
"""

ALL_ROWS = (0, 1, 2, 3, 4, 5, 6)
#: (shards, the rows of the batch, the rows whose gradient is NaN) of every step compared
STEPS = [
    (1, ALL_ROWS, ()),
    (2, ALL_ROWS, ()),
    (3, ALL_ROWS, ()),
    (1, (0, 1, 2, 3, 5, 6), ()),
    (1, ALL_ROWS, (4,)),
    (2, ALL_ROWS, (4,)),
    (1, (0, 1, 2, 3), ()),
    (2, ALL_ROWS, (4, 5, 6)),
]
Steps = dict[tuple[int, tuple[int, ...], tuple[int, ...]], dict[str, list[float]]]


@pytest.fixture(scope="module")
def computed() -> Steps:
    """Every step of ``STEPS``: losses of 3 optimizer steps, final w and b, rows dropped."""
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, json.dumps(STEPS)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    return dict(zip(STEPS, json.loads(result.stdout.splitlines()[-1]), strict=True))


def assert_same_step(left: dict[str, list[float]], right: dict[str, list[float]]) -> None:
    for key in ("losses", "w", "b"):
        assert left[key] == pytest.approx(right[key], rel=1e-12, abs=1e-14)


def test_sharded_steps_match_the_single_device_step(computed: Steps) -> None:
    single = computed[1, ALL_ROWS, ()]
    for shards in (2, 3):
        assert_same_step(computed[shards, ALL_ROWS, ()], single)
    assert single["losses"][2] < single["losses"][0]  # the steps do descend


def test_sharded_steps_drop_the_rows_the_single_device_step_drops(computed: Steps) -> None:
    """Row 4's gradient is NaN: every step is the step on the other six rows."""
    without = computed[1, (0, 1, 2, 3, 5, 6), ()]
    for shards in (1, 2):
        dropped = computed[shards, ALL_ROWS, (4,)]
        assert dropped["dropped"] == 3  # one row in each of the 3 steps
        assert_same_step(dropped, without)


def test_a_shard_that_keeps_no_row_leaves_the_others_their_step(computed: Steps) -> None:
    """Rows 4-6 are the whole second of 2 shards: the step is the one on rows 0-3."""
    dropped = computed[2, ALL_ROWS, (4, 5, 6)]
    assert dropped["dropped"] == 9
    assert_same_step(dropped, computed[1, (0, 1, 2, 3), ()])


def test_too_few_devices_is_a_one_line_error() -> None:
    script = (
        "import jax; jax.devices()\n"
        "from phbench import default_registry\n"
        "default_registry().backend('jax', shards=2)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode != 0
    assert "shards=2 needs 2 CPU devices but jax has 1" in result.stderr
