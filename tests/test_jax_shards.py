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
xp = backend.xp
rng = np.random.default_rng(0)
x, y = backend.asarray(rng.normal(size=(7, 3))), backend.asarray(rng.normal(size=(7,)))
params = backend.parameters({"w": np.ones(3), "b": np.zeros(1)})

def loss(p, x, y):  # a mean over the 7 rows, which 2 or 3 shards split unevenly
    return xp.mean((xp.tanh(x @ p["w"]) + p["b"][0] - y) ** 2)

optimizer = backend.optimizer(loss, params, OptimizerSettings(lr=0.1, clip=1.0))
losses = [optimizer.step(x, y) for _ in range(3)]
final = backend.parameters_to_numpy(optimizer.params)
print(json.dumps({"losses": losses, "w": final["w"].tolist(), "b": final["b"].tolist()}))
"""


def steps(shards: int) -> dict[str, list[float]]:
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(shards)], capture_output=True, text=True, timeout=300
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


def test_too_few_devices_is_a_one_line_error() -> None:
    script = (
        "import jax; jax.devices()\n"
        "from phbench import default_registry\n"
        "default_registry().backend('jax', shards=2)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert result.returncode != 0
    assert "shards=2 needs 2 CPU devices but jax has 1" in result.stderr
