"""The device option reaches every array a run makes.

On torch the CPU is the only device here, so a tensor made on the wrong device cannot be
seen by where it lies. Instead a ``TorchFunctionMode`` watches every torch call of a tiny
``policy`` and ``colearn`` run (controllers, models, data, evaluation): a factory (zeros,
eye, tensor, ...) called from phbench's or the plugins' code without a device is a tensor
made on the CPU whatever the run's device, and a tensor that numpy reads (``tensor +
ndarray`` computes in numpy) or a numpy array given to a torch operation is one that a
``cuda`` run could not compute with. On JAX a fresh interpreter shows two CPU devices and the
backend is put on the second, which is not JAX's default, so that every array the backend
makes (data, parameters, random keys and draws, rollouts, compiled results, optimizer
steps) can be seen to lie there. Where a GPU is visible, a tiny policy and colearn run
go on ``cuda`` (torch) and ``gpu`` (jax); elsewhere those tests are skipped.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import subprocess
import sys
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from tiny_options import COLEARN, POLICY
from torch.overrides import TorchFunctionMode

import phbench
from phbench.errors import PhbenchError
from phbench.experiments.base import get_kind
from phbench.sweep.config import parse_config
from phbench.sweep.expand import expand

#: phbench's and the built-in plugins' code: the frames whose tensors the audit checks
PROJECT = tuple(
    str(Path(phbench.__file__).resolve().parents[1] / part) for part in ("phbench", "plugins")
)
#: torch's functions that make a tensor from nothing or from data, on the default device
#: (the CPU) unless given one
FACTORIES = frozenset(
    {
        torch.tensor,
        torch.as_tensor,
        torch.asarray,
        torch.from_numpy,
        torch.zeros,
        torch.ones,
        torch.empty,
        torch.full,
        torch.eye,
        torch.arange,
        torch.linspace,
        torch.logspace,
        torch.rand,
        torch.randn,
        torch.randint,
        torch.randperm,
    }
)
#: the libraries between a project frame and torch (the array-API namespace wraps torch)
WRAPPERS = ("/torch/", "/array_api_compat/")


class DeviceAudit(TorchFunctionMode):
    """Records each torch call made by project code that puts a tensor on the default
    device or computes off the run's device: a factory without a device, numpy reading a
    tensor, an operation given a numpy array. ``found``: (what, file:line) -> how many
    times."""

    def __init__(self) -> None:
        super().__init__()
        self.found: dict[tuple[str, str], int] = {}

    def __torch_function__(
        self, func: Callable[..., Any], types: Any, args: Any = (), kwargs: Any = None
    ) -> Any:
        kwargs = kwargs or {}
        problem = self._problem(func, args, kwargs)
        if problem is not None:
            where = caller()
            if where.startswith(PROJECT):
                self.found[(problem, where)] = self.found.get((problem, where), 0) + 1
        return func(*args, **kwargs)

    @staticmethod
    def _problem(func: Callable[..., Any], args: Any, kwargs: dict[str, Any]) -> str | None:
        name = getattr(func, "__name__", repr(func))
        if func in FACTORIES:
            return None if kwargs.get("device") is not None else f"{name} without a device"
        if func is torch.Tensor.__array__:  # numpy reading a tensor: a CPU copy, or an error
            return "a tensor read by numpy"
        if any(isinstance(arg, np.ndarray) and arg.ndim for arg in args):
            return f"{name} given a numpy array"
        return None


def caller() -> str:
    """file:line of the nearest frame outside torch and the array-API namespace."""
    frame = sys._getframe(2)
    while frame is not None and any(part in frame.f_code.co_filename for part in WRAPPERS):
        frame = frame.f_back
    return "?" if frame is None else f"{frame.f_code.co_filename}:{frame.f_lineno}"


def run_spec(kind: str, options: dict[str, Any], backend: str, device: str) -> dict[str, Any]:
    """The resolved spec of a one-run sweep of ``kind`` on the torsional swing-up."""
    config = {
        "name": "devices",
        "experiment": {"kind": kind},
        "base": {
            "system": {"name": "torsional"},
            "task": "swingup",
            "backend": {"name": backend, "dtype": "float64", "device": device},
            "options": copy.deepcopy(options),
        },
    }
    [run] = expand(parse_config(config, "devices.yaml"), "devices.yaml")
    return run.spec


RUNS = {
    "policy-oes": ("policy", POLICY | {"controller": "oes"}),
    "policy-eb_pbc": ("policy", POLICY | {"controller": "eb_pbc"}),
    "colearn-oes-neural_ph": ("colearn", COLEARN),
    "colearn-neural-neural_ode": (
        "colearn",
        COLEARN | {"controller": "neural", "model": "neural_ode"},
    ),
}


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # numpy wrapping its result
def test_the_audit_finds_a_tensor_made_without_the_device() -> None:
    """A factory without a device and a numpy operand, in a frame of phbench's code."""
    code = compile(
        "import numpy as np, torch\nx = torch.zeros(2, dtype=torch.float64)\ny = x + np.ones(2)\n",
        str(Path(PROJECT[0]) / "probe.py"),
        "exec",
    )
    with DeviceAudit() as audit:
        exec(code, {})
    assert sorted(what for what, _ in audit.found) == [
        "a tensor read by numpy",
        "zeros without a device",
    ]


@pytest.mark.parametrize("name", list(RUNS))
def test_every_tensor_of_a_torch_run_is_made_on_its_device(name: str) -> None:
    kind, options = RUNS[name]
    spec = run_spec(kind, options, "torch", "cpu")
    with DeviceAudit() as audit:
        result = get_kind(kind).run(spec)
    assert result.status == "ok", result.message
    assert audit.found == {}


JAX_SCRIPT = """
import json
import jax
import numpy as np
from phbench import PortHamiltonian, default_registry, tree_leaves
from phbench.optim import OptimizerSettings
from phbench.policy.training import PolicyObjective, PolicySettings
from phbench.controller import ControllerSettings

jax.config.update("jax_num_cpu_devices", 2)
registry = default_registry()
backend = registry.backend("jax", dtype="float64", device="cpu:1")
ph = PortHamiltonian(registry.system("torsional"), backend)
task = ph.system.task("swingup")
controller = registry.info("controller", "pd_plus").factory(ControllerSettings())
objective = PolicyObjective(controller, ph, task, PolicySettings(horizon=0.06, batch=2))
z0 = objective.initial_states(0)
params = backend.parameters({"w": np.array([1.0, 2.0])})
optimizer = backend.optimizer(lambda p, x: backend.xp.sum((p["w"] * x) ** 2), params,
                              OptimizerSettings(lr=0.1))
optimizer.step(backend.asarray([1.0, -1.0]))
field = lambda t, z, args: -args * z
made = {
    "asarray": backend.asarray([1.0, 2.0]),
    "parameters": params,
    "key": backend.key(0),
    "uniform": backend.uniform(backend.key(0), (3,), -1.0, 1.0),
    "initial states": z0,
    "dynamics": ph.dynamics(z0, backend.asarray([[0.5], [0.5]])),
    "odeint": backend.odeint(field, z0, [0.0, 0.01, 0.02], args=backend.asarray(2.0)),
    "odeint checkpointed": backend.odeint(
        field, z0, [0.0, 0.01, 0.02, 0.03], args=backend.asarray(2.0), checkpoint_steps=2
    ),
    "jit": backend.jit(lambda x: x * 2.0)(backend.asarray([1.0])),
    "grad": backend.grad(lambda x: backend.xp.sum(x**2, axis=-1), z0),
    "optimizer step": optimizer.params,
}
print(json.dumps({
    "asked": str(jax.devices("cpu")[1]),
    "made": {
        name: sorted({str(device) for leaf in tree_leaves(value) for device in leaf.devices()})
        for name, value in made.items()
    },
}))
"""


@pytest.mark.skipif(importlib.util.find_spec("jax") is None, reason="needs jax")
def test_every_array_of_the_jax_backend_lies_on_its_device() -> None:
    """On the second of two CPU devices (JAX's default is the first)."""
    result = subprocess.run(
        [sys.executable, "-c", JAX_SCRIPT], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    devices = json.loads(result.stdout.splitlines()[-1])
    assert len(devices["made"]) == 11
    assert devices["made"] == {name: [devices["asked"]] for name in devices["made"]}


@pytest.mark.skipif(importlib.util.find_spec("jax") is None, reason="needs jax")
@pytest.mark.parametrize(
    ("device", "message"),
    [
        ("cpu:99", "device 'cpu:99' asked for, but jax sees {cpus} cpu device(s)"),
        ("cpu:one", "device 'cpu:one': the index after ':' must be a whole number"),
    ],
)
def test_a_jax_device_that_is_not_there_is_one_line(device: str, message: str) -> None:
    from phbench_plugins.backends.jax_backend import JaxBackend

    with pytest.raises(PhbenchError) as error:
        JaxBackend(device=device)
    assert str(error.value).splitlines() == [message.format(cpus=cpu_count())]


@pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA device is visible")
@pytest.mark.parametrize(
    ("device", "message"),
    [
        ("gpu", "device 'gpu' is not a torch device (cpu, cuda, cuda:k)"),
        ("cuda:1", "device 'cuda:1' asked for, but torch sees no CUDA device"),
    ],
)
def test_a_torch_device_that_is_not_there_is_one_line(device: str, message: str) -> None:
    from phbench_plugins.backends.torch_backend import TorchBackend

    with pytest.raises(PhbenchError) as error:
        TorchBackend(device=device)
    assert str(error.value).splitlines() == [message]


def cpu_count() -> int:
    import jax

    return len(jax.devices("cpu"))


@cache
def jax_gpu_visible() -> bool:
    """Whether JAX sees a GPU."""
    if importlib.util.find_spec("jax") is None:
        return False
    import jax

    try:
        return bool(jax.devices("gpu"))
    except RuntimeError:
        return False


GPU_RUNS = [RUNS["policy-oes"], RUNS["colearn-oes-neural_ph"]]


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device visible")
@pytest.mark.parametrize(("kind", "options"), GPU_RUNS, ids=["policy", "colearn"])
def test_a_tiny_run_on_cuda(kind: str, options: dict[str, Any]) -> None:
    """The run computes on the GPU (memory is allocated there) and finishes: a tensor on
    the CPU meeting one on the GPU would have raised."""
    torch.cuda.reset_peak_memory_stats()
    with DeviceAudit() as audit:
        result = get_kind(kind).run(run_spec(kind, options, "torch", "cuda"))
    assert result.status == "ok", result.message
    assert np.isfinite(result.metrics["loss"])
    assert audit.found == {}
    assert torch.cuda.max_memory_allocated() > 0


@pytest.mark.skipif(not jax_gpu_visible(), reason="no GPU visible to jax")
@pytest.mark.parametrize(("kind", "options"), GPU_RUNS, ids=["policy", "colearn"])
def test_a_tiny_run_on_a_jax_gpu(kind: str, options: dict[str, Any]) -> None:
    """The run finishes on the GPU, whose allocator has held memory for it."""
    import jax

    result = get_kind(kind).run(run_spec(kind, options, "jax", "gpu"))
    assert result.status == "ok", result.message
    assert np.isfinite(result.metrics["loss"])
    stats = jax.devices("gpu")[0].memory_stats() or {}
    assert stats.get("peak_bytes_in_use", 0) > 0
