"""The peer problem: the classic optimal energy-shaping setting, run by phbench and by torchdyn.

The problem (the energy-shaping example that the torchdyn library ships as a tutorial):

- plant: the torsional pendulum with J = 1 kg m^2, m = 1 kg, r = 1 m, k = 0.5 N m/rad,
  d = 0.01 N m s/rad, g = 9.81 m/s^2 (phbench's ``torsional`` defaults):
  q' = p / J,  p' = -k q - m g r sin q - d p / J + u;
- policy u = -dV*/dq - K*(q, p) p / J with V* a 1 -> 64 softplus -> 64 tanh -> 1 network
  and K* a 2 -> 64 softplus -> 1 softplus network of the raw (q, p); both last layers start
  at zero (V* = 0, K* = log 2), and both implementations start from the same numbers;
- a batch of 2048 initial states q0, p0 ~ U(-2 pi, 2 pi) per step; fixed-step rk4 on 30
  nodes over [0, 3] s (29 steps of 3/29 s), the effort integral c = int |u| dt integrated as
  an extra state;
- cost: the negative log-likelihood of z_T under N(0, sigma^2 I) (its normaliser included)
  plus the weighted effort, mean_i [ |z_T,i|^2 / (2 sigma^2) + log(2 pi sigma^2) ]
  + eta mean_i c_T,i with sigma^2 = 1e-3, eta = 0.01; one Adam step (lr 5e-3, no weight
  decay) per iteration.

phbench runs it as a ``phbench.policy.training.PolicyObjective`` of a controller with these
two networks, ``PeerEnergyShaping``, on each backend, for a task that declares the cost
above (``TASK``: ``cost="likelihood"`` of ``phbench.policy.costs``, whose running cost is
the L1 effort |u|), without the dissipation regularizer; dV*/dq is a forward tangent
through V* (``phbench.nn.mlp_apply_with_tangents``), so no autodiff runs inside the vector
field. torchdyn (when it is installed: ``pip install torchdyn==1.0.6``, then ``pip
uninstall torchvision``, whose CUDA build fails to import beside the CPU torch) runs the
same problem through its own ``ODEProblem`` with ``solver="rk4"``, the vector field written
the way its users write it (dV*/dq by ``torch.autograd.grad`` with ``create_graph=True``).
The tableaus differ (phbench: Kutta's 3/8 rule; torchdyn: the classic rk4), with the same
four stages per step: the ``first_loss`` column shows both give the same loss to a few
digits (``tests/test_peer_problem.py`` checks phbench's first loss against torchdyn's, where
it is installed, and against a numpy evaluation of the same cost, within 1e-4 relative).

JAX rows are run with ``shards`` 1 and 2 (``--shards``): with 2, the backend splits every
step's batch over two CPU devices (``JaxBackend(shards=2)``), one core each.

Timed: one whole optimizer step (rollout, gradient, update) on initial states drawn before
the clock starts; ``first_step_s`` is the first step (JAX: trace and compile), then the
median, min and max over ``--steps`` steps. The timed steps run in rounds, round r taking
step r of every case one after the other (each at its own torch thread count), so that the
machine's drift during the run (this 2-core machine's load moves a step by 20-40 % within
minutes) falls on every case alike and the ratios between cases are measured side by side.
``gflop`` is XLA's count of the jitted loss-and-gradient step (direct backprop, all 29 rk4
steps counted: ``benchmarks.roofline.steps_costs``; the same math everywhere; ``gbytes``:
XLA's bytes accessed); ``bound_s`` = gflop / the machine's best float32 matmul rate measured
in this run (either library, every core); ``ratio`` = median / bound; ``vs_torchdyn`` = this
row's median / torchdyn's fastest median in this run.

Usage::

    python -m benchmarks.peer_problem [--implementations phbench-jax phbench-torch torchdyn]
        [--gradients backprop adjoint] [--torch-threads 1 2] [--batch 2048] [--steps 10]
        [--out benchmarks/results] [--note TEXT]

``--note`` adds a line to the record's notes (e.g. what else used the machine).
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import Timing, provenance, start_jax_with_cpu_devices, write_results
from benchmarks.roofline import machine_peak, steps_costs, unrolled_odeint, xla_costs
from phbench import (
    Controller,
    OptimizerSettings,
    PortHamiltonian,
    Task,
    default_registry,
    mlp_apply,
    mlp_apply_with_tangents,
    mlp_init,
)
from phbench.policy.costs import CostSettings
from phbench.policy.training import PolicyObjective, PolicySettings

BENCHMARK = "peer-problem"
IMPLEMENTATIONS = ("phbench-jax", "phbench-torch", "torchdyn")
HORIZON_S = 3.0
NODES = 30
WIDTH = 64
LEARNING_RATE = 5e-3
EFFORT_WEIGHT = 0.01
TARGET_VARIANCE = 1e-3
POTENTIAL_ACTIVATIONS = ("softplus", "tanh", "linear")
DAMPING_ACTIVATIONS = ("softplus", "softplus")
TASK = Task(
    "regulation",
    (0.0,),
    q_box=(-2 * math.pi, 2 * math.pi),
    qdot_box=(-2 * math.pi, 2 * math.pi),
    doc="the peer problem: regulate to z* = 0 from U(-2 pi, 2 pi)^2",
    cost="likelihood",
)
COLUMNS = (
    "implementation",
    "shards",
    "gradient",
    "torch_threads",
    "batch",
    "first_loss",
    "first_step_s",
    "median_s",
    "min_s",
    "max_s",
    "gflop",
    "gbytes",
    "bound_s",
    "ratio",
    "vs_torchdyn",
)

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


STEP_S = HORIZON_S / (NODES - 1)


def peer_settings(batch: int, adjoint: bool, steps: int = NODES - 1) -> PolicySettings:
    """The peer problem's settings; ``steps`` rk4 steps of 3/29 s (29: the whole horizon)."""
    return PolicySettings(
        horizon=steps * STEP_S,
        dt=STEP_S,
        batch=batch,
        adjoint=adjoint,
        optimizer=OptimizerSettings(name="adam", lr=LEARNING_RATE, weight_decay=0.0),
        cost=CostSettings(eta=EFFORT_WEIGHT, sigma2=TARGET_VARIANCE, dissipation=False),
    )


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
    registry = default_registry()
    options = {"shards": shards} if backend_name == "jax" else {}
    ph = PortHamiltonian(
        registry.system("torsional"), registry.backend(backend_name, dtype="float32", **options)
    )
    return PolicyObjective(PeerEnergyShaping(), ph, TASK, peer_settings(batch, adjoint, steps))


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
        plant = default_registry().system("torsional")
        self.plant = plant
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
            dp = (
                -s.stiffness * q
                - s.mass * s.gravity * s.radius * torch.sin(q)
                - s.friction * p / s.inertia
                + u
            )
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
    and ``benchmarks.kernel_profile`` look at."""
    import jax

    objective = phbench_objective("jax", batch, adjoint, steps=steps)
    backend = objective.ph.backend
    arguments = (
        backend.parameters(initial_parameters()),
        backend.asarray(initial_batches(batch, 1)[0]),
    )
    return jax.value_and_grad(objective.loss), arguments, backend


def peer_costs(batch: int) -> dict[str, float]:
    """XLA's costs of the jitted loss-and-gradient (direct backprop) at ``batch``, every rk4
    step counted (``benchmarks.roofline.steps_costs``)."""

    def count(steps: int) -> dict[str, float]:
        step, arguments, backend = gradient_step(batch, adjoint=False, steps=steps)
        with unrolled_odeint(backend):
            return xla_costs(step, *arguments)

    return steps_costs(count, NODES - 1)


def torchdyn_installed() -> bool:
    try:
        import torchdyn  # noqa: F401
    except ImportError:
        return False
    return True


def cases(args: argparse.Namespace) -> list[tuple[str, str, int | None, int]]:
    """(implementation, gradient, torch threads or None for JAX, shards) in running order."""
    selected = []
    for implementation in args.implementations:
        if implementation == "torchdyn" and not torchdyn_installed():
            print("torchdyn is not installed: its rows are left out", file=sys.stderr)
            continue
        for gradient in args.gradients:
            if implementation == "phbench-jax":
                selected += [(implementation, gradient, None, n) for n in args.shards]
            else:
                selected += [(implementation, gradient, t, 1) for t in args.torch_threads]
    return selected


def make_stepper(
    implementation: str, gradient: str, shards: int, batch: int
) -> Callable[[np.ndarray], float]:
    """One optimizer step of a case per call (torch's thread count set by the caller)."""
    adjoint = gradient == "adjoint"
    if implementation == "torchdyn":
        return torchdyn_stepper(batch, adjoint)
    return phbench_stepper(implementation.removeprefix("phbench-"), batch, adjoint, shards)


def use_threads(threads: int | None) -> None:
    """torch's intra-op thread count for a torch case (None: a JAX case, left as it is)."""
    if threads is not None:
        torch.set_num_threads(threads)


def time_cases(
    selected: Sequence[tuple[str, str, int | None, int]], args: argparse.Namespace
) -> list[dict[str, Any]]:
    """Each case's first step (JAX compiles there) case by case, then ``args.steps`` timed
    rounds of one step of every case; one row per case."""
    batches = initial_batches(args.batch, args.steps + 1)
    steppers, firsts = [], []
    for implementation, gradient, threads, shards in selected:
        use_threads(threads)
        step = make_stepper(implementation, gradient, shards, args.batch)
        start = time.perf_counter()
        loss = step(batches[0])
        steppers.append(step)
        firsts.append((loss, time.perf_counter() - start))
    seconds: list[list[float]] = [[] for _ in selected]
    for z0 in batches[1:]:
        for (_, _, threads, _), step, record in zip(selected, steppers, seconds, strict=True):
            use_threads(threads)
            start = time.perf_counter()
            step(z0)
            record.append(time.perf_counter() - start)
    rows = []
    for case, (loss, first), record in zip(selected, firsts, seconds, strict=True):
        implementation, gradient, threads, shards = case
        timing = Timing(tuple(record))
        rows.append(
            {
                "implementation": implementation,
                "shards": shards,
                "gradient": gradient,
                "torch_threads": "" if threads is None else threads,
                "dtype": "float32",
                "batch": args.batch,
                "first_loss": loss,
                "first_step_s": first,
                "median_s": timing.median,
                "min_s": timing.minimum,
                "max_s": timing.maximum,
                "repeats": timing.repeats,
            }
        )
    return rows


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.peer_problem")
    parser.add_argument("--implementations", nargs="+", default=list(IMPLEMENTATIONS))
    parser.add_argument("--gradients", nargs="+", default=["backprop", "adjoint"])
    parser.add_argument("--torch-threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--shards", nargs="+", type=int, default=[1, 2], help="jax rows")
    parser.add_argument("--batch", type=int, default=2048)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument(
        "--note", default="", help="a line for the record's notes (what else used the machine)"
    )
    args = parser.parse_args(argv)
    unknown = sorted(set(args.implementations) - set(IMPLEMENTATIONS))
    if unknown:
        parser.error(f"unknown implementation {unknown[0]!r} (known: {', '.join(IMPLEMENTATIONS)})")
    return args


def measure(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every case's row, with the FLOP bound and the ratio to torchdyn's fastest step."""
    rows = time_cases(cases(args), args)
    costs = peer_costs(args.batch)
    flops = costs["flops"]
    peak = machine_peak("float32")
    peer = [row["median_s"] for row in rows if row["implementation"] == "torchdyn"]
    for row in rows:
        row["gflop"] = flops / 1e9
        row["gbytes"] = costs["bytes accessed"] / 1e9
        row["peak_gflops"] = peak
        row["bound_s"] = flops / (peak * 1e9)
        row["ratio"] = row["median_s"] / row["bound_s"]
        row["vs_torchdyn"] = row["median_s"] / min(peer) if peer else ""
    return rows


def record_notes(arguments: Sequence[str], torchdyn: str, note: str) -> str:
    """The record's notes: the command, torchdyn's version, how the cases ran and, when
    given, ``note`` (e.g. what else used the machine) as a line of its own."""
    notes = (
        f"- command: `python -m benchmarks.peer_problem {shlex.join(arguments)}`\n"
        f"- torchdyn {torchdyn}; the problem, the timing and the columns are "
        "described in `benchmarks/peer_problem.py`. JAX keeps XLA's default CPU threading; "
        "torch rows run at `torch_threads` intra-op threads; jax rows with `shards` 2 split "
        "each step's batch over 2 CPU devices (one thread each, gradients averaged). The "
        "timed steps run in rounds of one step of every case, so that drift falls on all."
    )
    return notes + (f"\n- {note}" if note else "")


def main(argv: Sequence[str] | None = None) -> int:
    arguments = sys.argv[1:] if argv is None else list(argv)
    args = parse(arguments)
    start_jax_with_cpu_devices(max(args.shards))
    machine = provenance() | {"torchdyn": "not installed"}
    if torchdyn_installed():
        from benchmarks.common import package_version

        machine["torchdyn"] = package_version("torchdyn")
    rows = measure(args)
    notes = record_notes(arguments, machine["torchdyn"], args.note)
    print(write_results(args.out, BENCHMARK, machine, rows, COLUMNS, "Peer problem", notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
