"""A JAX optimizer step split over CPU devices is the step on one device.

Each case runs in a fresh interpreter: the number of CPU devices is fixed when JAX starts.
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

backend = default_registry().backend("jax", dtype="float64", shards=int(sys.argv[1]))
rows = [int(row) for row in sys.argv[2].split(",")]  # the rows of the batch
nan_rows = [int(row) for row in sys.argv[3].split(",") if row]  # rows with a NaN gradient
xp = backend.xp
rng = np.random.default_rng(0)
x, y = rng.normal(size=(7, 3))[rows], rng.normal(size=(7,))[rows]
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
print(json.dumps({"losses": losses, "w": final["w"].tolist(), "b": final["b"].tolist(),
                  "dropped": optimizer.dropped}))
"""

ALL_ROWS = "0,1,2,3,4,5,6"


def steps(shards: int, rows: str = ALL_ROWS, nan_rows: str = "") -> dict[str, list[float]]:
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(shards), rows, nan_rows],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_sharded_steps_match_the_single_device_step() -> None:
    single = steps(1)
    for shards in (2, 3):
        split = steps(shards)
        for key in ("losses", "w", "b"):
            assert split[key] == pytest.approx(single[key], rel=1e-12, abs=1e-14)
    assert single["losses"][2] < single["losses"][0]  # the steps do descend


def test_sharded_steps_drop_the_rows_the_single_device_step_drops() -> None:
    """Row 4's gradient is NaN: every step is the step on the other six rows."""
    without = steps(1, "0,1,2,3,5,6")
    for shards in (1, 2):
        dropped = steps(shards, ALL_ROWS, nan_rows="4")
        assert dropped["dropped"] == 3  # one row in each of the 3 steps
        for key in ("losses", "w", "b"):
            assert dropped[key] == pytest.approx(without[key], rel=1e-12, abs=1e-14)


def test_a_shard_that_keeps_no_row_leaves_the_others_their_step() -> None:
    """Rows 4-6 are the whole second of 2 shards: the step is the one on rows 0-3."""
    without = steps(1, "0,1,2,3")
    dropped = steps(2, ALL_ROWS, nan_rows="4,5,6")
    assert dropped["dropped"] == 9
    for key in ("losses", "w", "b"):
        assert dropped[key] == pytest.approx(without[key], rel=1e-12, abs=1e-14)


def test_too_few_devices_is_a_one_line_error() -> None:
    script = (
        "import jax; jax.devices()\n"
        "from phbench import default_registry\n"
        "default_registry().backend('jax', shards=2)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode != 0
    assert "shards=2 needs 2 CPU devices but jax has 1" in result.stderr
