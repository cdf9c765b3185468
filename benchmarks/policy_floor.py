"""The FLOP floor of a co-learning run's policy steps: the least time this machine needs.

The run is the one of ``CONFIG`` whose swept values match every ``--where COLUMN=VALUE``
(as in ``benchmarks.run_profile``), a ``colearn`` run with paradigm ``learned``. Its
design model is the run's model plugin at the run's widths (initial weights: the FLOP
count does not depend on their values), bound to the run's backend (jax); its policy step
is one Adam step of ``phbench.policy.training.PolicyObjective`` with the run's controller
(from its initial parameters, ``initial_policy`` without a gain grid),
batch, horizon, rk4 step and cost. Reported, per policy step:

- ``gflop``: XLA's count of the jitted loss-and-gradient step (direct backprop), every
  rk4 step of the horizon counted (``benchmarks.roofline.steps_costs``);
- ``bound_s`` = gflop / ``peak_gflops``, the machine's best float32 matmul rate measured in
  this process (``benchmarks.roofline.machine_peak``);
- ``native``: whether the networks' narrow-layer weight gradients use phbench's native
  kernel (``phbench_plugins.backends.native_kernels``; ``PHBENCH_JAX_NATIVE=0/1`` sets it);
- ``median_step_s``: the median of ``--steps`` timed steps of the real program after the
  first (compiling) one, ``ratio`` = median / bound;

and for the run: ``steps`` = outer iterations x policy steps per phi-step, ``floor_s`` =
steps x bound_s, the time the policy steps alone take at the machine's matmul rate, a lower
bound on the whole run (the model fits, the data collection and the records come on top),
and ``at_median_s`` = steps x median_step_s; ``per_state_ms`` = median_step_s / batch.
``--batches`` gives one row per batch size, the same step at that batch: per-state time
that stays flat as the batch grows means the step is compute-bound (more states per step
cannot make it cheaper), one that falls means fixed costs per step dominate.

    python -m benchmarks.policy_floor configs/paper/two_link-paradigms.yaml \\
        --where controller=oes paradigm=learned seed=0 [--steps 3] [--batches 16 64 256]
        [--out benchmarks/results]
"""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import Any

import numpy as np

from benchmarks.common import provenance, write_results
from benchmarks.policy_step import timed_steps, trainable_loss
from benchmarks.roofline import machine_peak, steps_costs, unrolled_odeint, xla_costs
from benchmarks.run_profile import run_arguments, select
from phbench.colearn.steps import bind
from phbench.errors import PhbenchError
from phbench.experiments.base import resolve
from phbench.experiments.colearn import ColearnOptions
from phbench.policy.known_plant import initial_policy
from phbench.policy.training import PolicyObjective, PolicySettings
from phbench.seeds import stream

BENCHMARK = "policy-floor"
COLUMNS = (
    "batch",
    "native",
    "gflop",
    "peak_gflops",
    "bound_s",
    "median_step_s",
    "ratio",
    "steps",
    "floor_s",
    "at_median_s",
    "per_state_ms",
)


class PolicyStep:
    """The run's policy loss on its (initial) learned design model, per ``PolicySettings``."""

    def __init__(self, spec: dict[str, Any]) -> None:
        options = ColearnOptions.model_validate(spec["experiment"]["options"])
        if options.paradigm != "learned":
            raise PhbenchError("policy_floor needs a colearn run with paradigm learned")
        self.system, self.task, self.backend = resolve(spec)
        if self.backend.name != "jax":
            raise PhbenchError("policy_floor counts FLOPs with XLA: the run needs backend jax")
        seed = spec["seed"]
        model = options.model_choice().create(self.system, stream(seed, "model_init"))
        self.design = bind(model, model.params, self.backend)
        self.controller = options.make_controller()
        self.settings: PolicySettings = options.policy_settings(seed)
        self.outer_iterations = options.rounds
        self.initial = initial_policy(
            self.controller, self.design, self.task, self.settings, seed, gain_grid=False
        )

    def with_batch(self, batch: int | None) -> PolicyStep:
        """The same step on ``batch`` initial states (None: the run's own batch)."""
        if batch is None:
            return self
        other = copy.copy(self)
        other.settings = replace(self.settings, batch=batch)
        return other

    def loss_and_state(self, settings: PolicySettings) -> tuple[Any, Any, PolicyObjective]:
        """(loss(trainable, z0), the trainable parameters on the backend, the objective)."""
        objective = PolicyObjective(self.controller, self.design, self.task, settings)
        return (*trainable_loss(objective, self.initial), objective)

    def costs(self) -> dict[str, float]:
        """XLA's costs of one loss-and-gradient step, every rk4 step of the horizon counted."""
        import jax

        dt = self.settings.dt

        def count(solver_steps: int) -> dict[str, float]:
            loss, params, objective = self.loss_and_state(
                replace(self.settings, horizon=solver_steps * dt, adjoint=False)
            )
            with unrolled_odeint(self.backend):
                return xla_costs(jax.value_and_grad(loss), params, objective.initial_states(0))

        return steps_costs(count, round(self.settings.horizon / dt))

    def step_times(self, steps: int) -> list[float]:
        """Wall times of ``steps`` optimizer steps of the run's program after the first."""
        loss, params, objective = self.loss_and_state(self.settings)
        return timed_steps(objective, loss, params, steps)[1]


def native_weight_gradients() -> bool:
    """Whether the jax backend takes the 64-wide layers' weight gradients from phbench's
    native kernel in this process (``PHBENCH_JAX_NATIVE``, the CPU's vector width)."""
    import jax.numpy as jnp
    from phbench_plugins.backends.native_kernels import uses_native

    return uses_native(jnp.ones((8, 64), "float32"), jnp.ones((64, 64), "float32"))


def floor_row(step: PolicyStep, timed: int, peak: float) -> dict[str, Any]:
    """The row of one step at its batch: FLOPs, bound, ``timed`` timed steps, floor."""
    flops = step.costs()["flops"]
    median = float(np.median(step.step_times(timed)))
    bound = flops / (peak * 1e9)
    steps = step.outer_iterations * step.settings.iters
    return {
        "batch": step.settings.batch,
        "native": native_weight_gradients(),
        "gflop": flops / 1e9,  # unrounded: a small step's count is a few MFLOP
        "peak_gflops": peak,
        "bound_s": bound,
        "median_step_s": round(median, 4),
        "ratio": round(median / bound, 2),
        "steps": steps,
        "floor_s": round(steps * bound, 1),
        "at_median_s": round(steps * median, 1),
        "per_state_ms": round(1e3 * median / step.settings.batch, 3),
    }


def main(argv: list[str] | None = None) -> None:
    parser = run_arguments(__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3, help="timed policy steps")
    parser.add_argument(
        "--batches", type=int, nargs="*", default=[], help="batch sizes (default: the run's)"
    )
    args = parser.parse_args(argv)
    run = select(args.config, dict(item.split("=", 1) for item in args.where))
    machine = provenance()
    peak = machine_peak("float32")
    step = PolicyStep(run.spec)
    batches = args.batches or [None]
    rows = [floor_row(step.with_batch(batch), args.steps, peak) for batch in batches]
    settings = step.settings
    notes = (
        f"Run {run.run_id} of `{args.config}` ({', '.join(args.where) or 'the only run'}): "
        f"{step.system.name}, controller {step.controller.name}, batch {settings.batch} "
        "(rows of other batches: the same step at that batch), "
        f"rk4 dt {settings.dt} s over {settings.horizon} s, {step.outer_iterations} outer "
        f"iterations x {settings.iters} policy steps; design model: the run's learned model "
        "at its widths. floor_s: the policy steps alone at the machine's float32 matmul rate "
        "(a lower bound on the run); median of the timed steps after the first, on this "
        "machine as loaded at the start (load_1m above); per_state_ms: the median step per "
        "initial state of its batch (flat in the batch when the step is compute-bound, "
        "falling when fixed costs per step dominate)."
    )
    name = BENCHMARK + (f"-{args.label}" if args.label else "")
    print(write_results(args.out, name, machine, rows, COLUMNS, "Policy-step floor", notes))


if __name__ == "__main__":
    main()
