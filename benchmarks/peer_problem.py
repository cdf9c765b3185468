"""The peer problem: the classic optimal energy-shaping setting (the example torchdyn ships
as a tutorial), run by phbench and by torchdyn.

- plant: the torsional pendulum at phbench's defaults, J = 1 kg m^2, m = 1 kg, r = 1 m,
  k = 0.5 N m/rad, d = 0.01 N m s/rad, g = 9.81 m/s^2:
  q' = p / J,  p' = -k q - m g r sin q - d p / J + u;
- policy u = -dV*/dq - K*(q, p) p / J, V* a 1 -> 64 softplus -> 64 tanh -> 1 network, K* a
  2 -> 64 softplus -> 1 softplus network of the raw (q, p), both last layers zero at the
  start (V* = 0, K* = log 2); every implementation starts from the same numbers;
- per Adam step (lr 5e-3, no weight decay): 2048 initial states (q0, p0) ~ U(-2 pi, 2 pi)^2,
  rk4 on 30 nodes over [0, 3] s with the effort c = int |u| dt as an extra state, and the
  cost mean_i [ |z_T,i|^2 / (2 sigma^2) + log(2 pi sigma^2) ] + eta mean_i c_T,i (the
  likelihood of z_T under N(0, sigma^2 I) and the weighted effort), sigma^2 = 1e-3,
  eta = 0.01.

phbench runs a ``PolicyObjective`` of ``PeerEnergyShaping`` for ``TASK``, dV*/dq a forward
tangent through V*; torchdyn (when installed) its ``ODEProblem`` with ``solver="rk4"`` (the
classic tableau; phbench's is Kutta's 3/8 rule), dV*/dq by ``torch.autograd.grad``. Timed:
whole steps (``time_cases``); the bound is that of the loss-and-gradient step with all 29
rk4 steps counted; ``vs_torchdyn`` = median / torchdyn's fastest median.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
import torch

from benchmarks.harness import (
    SHARDS_NOTE,
    Timing,
    benchmark_parser,
    library_cases,
    make_backend,
    package_version,
    start,
    start_jax_with_cpu_devices,
    time_call,
    use_torch_threads,
)
from benchmarks.roofline import BOUND_NOTE, UNROLLED_NOTE, bound_columns, unrolled_costs
from phbench import Controller, OptimizerSettings, PortHamiltonian, Task, default_registry
from phbench.nn import mlp_apply, mlp_apply_with_tangents, mlp_init
from phbench.policy.costs import CostSettings
from phbench.policy.training import PolicyObjective, PolicySettings

BENCHMARK = "peer-problem"
#: Each implementation and the array library its steps run on.
LIBRARIES = {"phbench-jax": "jax", "phbench-torch": "torch", "torchdyn": "torch"}
HORIZON_S = 3.0
NODES = 30
STEP_S = HORIZON_S / (NODES - 1)
WIDTH = 64
LEARNING_RATE = 5e-3
EFFORT_WEIGHT = 0.01
TARGET_VARIANCE = 1e-3
POTENTIAL_ACTIVATIONS = ("softplus", "tanh", "linear")
DAMPING_ACTIVATIONS = ("softplus", "softplus")
TASK = Task(
    "regulation", (0.0,), q_box=(-2 * math.pi, 2 * math.pi), qdot_box=(-2 * math.pi, 2 * math.pi),
    doc="the peer problem: regulate to z* = 0 from U(-2 pi, 2 pi)^2", cost="likelihood",
)  # fmt: skip
COLUMNS = (
    "implementation", "shards", "gradient", "torch_threads", "batch", "first_loss", "first_step_s",
    "median_s", "min_s", "max_s", "gflop", "gbytes", "bound_s", "ratio", "vs_torchdyn",
)  # fmt: skip
#: (implementation, gradient, shards, torch threads) of a case.
Case = tuple[str, str, int, int | str]
Array = Any


class PeerEnergyShaping(Controller):
    """u = -dV*/dq - K*(z) g^T M^-1 p with the peer problem's V* and K* (no input scaling),
    for a plant with one degree of freedom (the tangent of the single input q is 1)."""

    name = "peer-energy-shaping"
    passive = False

    def init_params(self, rng: np.random.Generator, ph: PortHamiltonian, task: Task) -> Any:
        if ph.n != 1:
            raise ValueError(f"the peer problem has one degree of freedom, not {ph.n}")
        return {
            "potential": mlp_init(rng, [ph.n, WIDTH, WIDTH, 1], zero_last=True),
            "damping": mlp_init(rng, [2 * ph.n, WIDTH, ph.m], zero_last=True),
        }

    def control(self, t: Array, z: Array, params: Any, ph: PortHamiltonian, task: Task) -> Array:
        xp = ph.xp
        q, p = ph.split(z)
        _, [dv_dq] = mlp_apply_with_tangents(
            xp, params["potential"], q, [xp.ones_like(q)], POTENTIAL_ACTIVATIONS
        )
        gains = mlp_apply(xp, params["damping"], z, DAMPING_ACTIVATIONS)
        velocity = (ph.system.mass_inv(xp, q) @ p[:, :, None])[:, :, 0]
        output = xp.matrix_transpose(ph.system.input_matrix(xp, q)) @ velocity[:, :, None]
        return -dv_dq - gains * output[:, :, 0]


def initial_parameters() -> dict[str, Any]:
    """The networks' starting numbers (numpy, seed 0), shared by every implementation."""
    registry = default_registry()
    ph = PortHamiltonian(registry.system("torsional"), registry.backend("torch"))
    return PeerEnergyShaping().init_params(np.random.default_rng(0), ph, TASK)


def initial_batches(batch: int, count: int) -> list[np.ndarray]:
    """``count`` batches of z0 = (q0, p0) ~ U(-2 pi, 2 pi)^2 (J = 1), float64 numpy."""
    rng = np.random.default_rng(1)
    return [rng.uniform(-2 * math.pi, 2 * math.pi, size=(batch, 2)) for _ in range(count)]


def phbench_objective(
    backend_name: str, batch: int, adjoint: bool, shards: int = 1, steps: int = NODES - 1
) -> PolicyObjective:
    """phbench's peer objective on ``backend_name`` in float32, over ``steps`` rk4 steps of
    3/29 s (29: the whole horizon)."""
    settings = PolicySettings(
        horizon=steps * STEP_S, dt=STEP_S, batch=batch, adjoint=adjoint,
        optimizer=OptimizerSettings(name="adam", lr=LEARNING_RATE, weight_decay=0.0),
        cost=CostSettings(eta=EFFORT_WEIGHT, sigma2=TARGET_VARIANCE, dissipation=False),
    )  # fmt: skip
    backend = make_backend(backend_name, "float32", shards)
    ph = PortHamiltonian(default_registry().system("torsional"), backend)
    return PolicyObjective(PeerEnergyShaping(), ph, TASK, settings)


def phbench_stepper(
    backend_name: str, batch: int, adjoint: bool, shards: int
) -> Callable[[np.ndarray], float]:
    """One Adam step of phbench's peer objective on ``backend_name`` per call."""
    objective = phbench_objective(backend_name, batch, adjoint, shards)
    backend = objective.ph.backend
    optimizer = backend.optimizer(
        objective.loss, backend.parameters(initial_parameters()), objective.settings.optimizer
    )
    return lambda z0: optimizer.step(backend.asarray(z0))


def torch_mlp(layers: Sequence[dict[str, np.ndarray]], activations: Sequence[str]) -> Any:
    """A ``torch.nn.Sequential`` holding the same numbers as a phbench MLP (float32)."""
    modules: list[torch.nn.Module] = []
    for layer, name in zip(layers, activations, strict=True):
        linear = torch.nn.Linear(*layer["w"].shape)
        with torch.no_grad():
            linear.weight.copy_(torch.as_tensor(layer["w"].T))
            linear.bias.copy_(torch.as_tensor(layer["b"]))
        modules.append(linear)
        if name != "linear":
            modules.append({"softplus": torch.nn.Softplus(), "tanh": torch.nn.Tanh()}[name])
    return torch.nn.Sequential(*modules)


class TorchdynField(torch.nn.Module):
    """d/dt (q, p, c) of the peer problem, dV*/dq by autograd (the torchdyn users' way)."""

    def __init__(self, params: dict[str, Any]) -> None:
        super().__init__()
        self.plant = default_registry().system("torsional")
        self.potential = torch_mlp(params["potential"], POTENTIAL_ACTIVATIONS)
        self.damping = torch_mlp(params["damping"], DAMPING_ACTIVATIONS)

    def forward(self, t: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        s = self.plant
        with torch.set_grad_enabled(True):
            q, p = x[:, :1], x[:, 1:2]
            if not q.requires_grad:
                q = q.requires_grad_(True)
            dv_dq = torch.autograd.grad(self.potential(q).sum(), q, create_graph=True)[0]
            u = -dv_dq - self.damping(x[:, :2]) * p / s.inertia
            dq = p / s.inertia
            gravity = s.mass * s.gravity * s.radius * torch.sin(q)
            dp = -s.stiffness * q - gravity - s.friction * p / s.inertia + u
            return torch.cat([dq, dp, u.abs()], dim=1)


def torchdyn_stepper(batch: int, adjoint: bool) -> Callable[[np.ndarray], float]:
    """One Adam step of the peer problem through torchdyn's ``ODEProblem`` per call."""
    from torchdyn.core import ODEProblem

    field = TorchdynField(initial_parameters())
    problem = ODEProblem(field, solver="rk4", sensitivity="adjoint" if adjoint else "autograd")
    optimizer = torch.optim.Adam(field.parameters(), lr=LEARNING_RATE)
    t_span = torch.linspace(0.0, HORIZON_S, NODES)
    target = torch.distributions.Normal(torch.zeros(1, 2), math.sqrt(TARGET_VARIANCE))

    def step(z0: np.ndarray) -> float:
        x0 = torch.cat([torch.as_tensor(z0, dtype=torch.float32), torch.zeros(batch, 1)], 1)
        optimizer.zero_grad(set_to_none=True)
        _, trajectory = problem.odeint(x0, t_span)
        final = trajectory[-1]
        nll = -target.log_prob(final[:, :2]).sum(1).mean()
        loss = nll + EFFORT_WEIGHT * final[:, 2].mean()
        loss.backward()
        optimizer.step()
        return float(loss.detach())

    return step


def gradient_step(
    batch: int, adjoint: bool, steps: int = NODES - 1
) -> tuple[Callable[..., Any], tuple[Any, ...], Any]:
    """(value_and_grad of phbench's peer loss on jax, its arguments: the initial parameters
    and the first batch of initial states, the backend): the program that the FLOP count
    and ``benchmarks.diagnostics.kernel_profile`` look at."""
    import jax

    objective = phbench_objective("jax", batch, adjoint, steps=steps)
    backend = objective.ph.backend
    z0 = backend.asarray(initial_batches(batch, 1)[0])
    arguments = (backend.parameters(initial_parameters()), z0)
    return jax.value_and_grad(objective.loss), arguments, backend


def torchdyn_installed() -> bool:
    try:
        import torchdyn  # noqa: F401
    except ImportError:
        return False
    return True


def cases(args: argparse.Namespace) -> list[Case]:
    """Every case in running order; torchdyn's are left out, with a warning, where it is not
    installed."""
    selected = []
    for implementation in args.implementations:
        if implementation == "torchdyn" and not torchdyn_installed():
            print("torchdyn is not installed: its rows are left out", file=sys.stderr)
            continue
        library = LIBRARIES[implementation]
        selected += [
            (implementation, gradient, shards, threads)
            for gradient in args.gradients
            for shards, threads in library_cases(library, args.shards, args.threads)
        ]
    return selected


def make_stepper(
    implementation: str, gradient: str, shards: int, batch: int
) -> Callable[[np.ndarray], float]:
    """One optimizer step of a case per call, returning its loss (torch's thread count set
    by the caller)."""
    adjoint = gradient == "adjoint"
    if implementation == "torchdyn":
        return torchdyn_stepper(batch, adjoint)
    return phbench_stepper(LIBRARIES[implementation], batch, adjoint, shards)


def time_cases(selected: Sequence[Case], batch: int, steps: int) -> list[dict[str, Any]]:
    """Each case's first step (JAX compiles there) case by case, then ``steps`` timed
    rounds of one step of every case; one row per case."""
    batches = initial_batches(batch, steps + 1)
    rows, steppers = [], []
    for implementation, gradient, shards, threads in selected:
        use_torch_threads(threads)
        steppers.append(make_stepper(implementation, gradient, shards, batch))
        start_s = time.perf_counter()
        loss = steppers[-1](batches[0])
        rows.append({
            "implementation": implementation, "shards": shards, "gradient": gradient,
            "torch_threads": threads, "dtype": "float32", "batch": batch, "first_loss": loss,
            "first_step_s": time.perf_counter() - start_s,
        })  # fmt: skip
    seconds: list[list[float]] = [[] for _ in selected]
    for z0 in batches[1:]:
        for case, step, record in zip(selected, steppers, seconds, strict=True):
            use_torch_threads(case[3])
            record.append(time_call(partial(step, z0)))
    for row, record in zip(rows, seconds, strict=True):
        timing = Timing.of(record)
        row |= {"median_s": timing.median, "min_s": timing.minimum, "max_s": timing.maximum}
        row["repeats"] = timing.repeats
    return rows


def measure(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every case's row, with the FLOP bound and the ratio to torchdyn's fastest step."""
    rows = time_cases(cases(args), args.batch, args.steps)
    costs = unrolled_costs(partial(gradient_step, args.batch, False), NODES - 1)
    counted = {key: costs[key] for key in ("flops", "bytes accessed")}
    peer = [row["median_s"] for row in rows if row["implementation"] == "torchdyn"]
    return [
        row
        | bound_columns(counted, "float32", row["median_s"])
        | {"vs_torchdyn": row["median_s"] / min(peer) if peer else ""}
        for row in rows
    ]


def method_note(torchdyn: str) -> str:
    """The record's line on torchdyn's version and how the cases ran."""
    return (
        f"torchdyn {torchdyn}; the problem, the timing and the columns are described in "
        "`benchmarks/peer_problem.py`. JAX keeps XLA's default CPU threading; torch rows run "
        f"at `torch_threads` intra-op threads; {SHARDS_NOTE} The timed steps run in rounds of "
        "one step of every case, so that drift falls on all."
    )


def parser() -> argparse.ArgumentParser:
    """The benchmark's arguments (``benchmarks.harness.benchmark_parser`` and its own)."""
    parser = benchmark_parser("benchmarks.peer_problem", threads=[1, 2])
    parser.add_argument(
        "--implementations", nargs="+", choices=list(LIBRARIES), default=list(LIBRARIES)
    )
    parser.add_argument("--gradients", nargs="+", default=["backprop", "adjoint"])
    parser.add_argument("--shards", nargs="+", type=int, default=[1, 2], help="jax rows")
    parser.add_argument("--batch", type=int, default=2048)
    parser.add_argument("--steps", type=int, default=10)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    run = start(parser(), argv)
    start_jax_with_cpu_devices(max(run.args.shards))
    torchdyn = package_version("torchdyn") if torchdyn_installed() else "not installed"
    run.machine["torchdyn"] = torchdyn
    notes = (method_note(torchdyn), UNROLLED_NOTE, BOUND_NOTE)
    run.write(BENCHMARK, "Peer problem", measure(run.args), COLUMNS, *notes)


if __name__ == "__main__":
    main()
