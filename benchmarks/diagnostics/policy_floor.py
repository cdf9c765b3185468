"""The FLOP floor of a co-learning run's policy steps: the least time this machine needs.

The selected run (``colearn``, paradigm ``learned``, backend jax) gives the policy step: one
Adam step of ``PolicyObjective`` with its controller (initial parameters), batch, horizon,
rk4 step and cost, on its learned design model (initial weights). Per step: ``gflop`` (XLA's
count, every rk4 step counted), ``bound_s`` = gflop / ``peak_gflops`` (the best float32
matmul rate in this process), ``native`` (the narrow layers' weight gradients on phbench's
native kernel), ``median_step_s`` (of ``--steps`` after the first), ``ratio`` = median /
bound, ``per_state_ms`` = median / batch; for the run, ``steps`` = outer iterations x
policy steps per phi-step, ``floor_s`` = steps x bound_s and ``at_median_s`` = steps x
median. ``--batches``: one row per batch size.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from benchmarks.harness import benchmark_parser, run_named, selected_run, start
from benchmarks.policy_step import loss_gradient, timed_steps, trainable_loss
from benchmarks.roofline import machine_peak, unrolled_costs
from phbench.colearn.steps import bind
from phbench.experiments.base import resolve
from phbench.experiments.colearn import ColearnOptions
from phbench.policy.known_plant import initial_policy
from phbench.policy.training import PolicyObjective, PolicySettings
from phbench.seeds import stream

NAME = "policy-floor"


class PolicyStep:
    """The run's policy loss on its (initial) learned design model, per ``PolicySettings``."""

    def __init__(self, spec: dict[str, Any]) -> None:
        """Refuses (one-line error) a run that is not ``colearn``, ``learned``, on jax."""
        experiment, backend = spec["experiment"], spec["backend"]["name"]
        if experiment["kind"] != "colearn" or experiment["options"].get("paradigm") != "learned":
            raise SystemExit("error: the run must be a colearn run with paradigm learned")
        if backend != "jax":
            raise SystemExit(f"error: backend {backend}: FLOPs are counted by XLA, use jax")
        options = ColearnOptions.model_validate(experiment["options"])
        self.system, self.task, self.backend = resolve(spec)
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
        other = copy.copy(self)
        other.settings = replace(self.settings, batch=batch or self.settings.batch)
        return other

    def objective_and_loss(self, settings: PolicySettings) -> tuple[PolicyObjective, Any, Any]:
        """(the objective, loss(trainable, z0), the trainable parameters on the backend)."""
        objective = PolicyObjective(self.controller, self.design, self.task, settings)
        return (objective, *trainable_loss(objective, self.initial))

    def costs(self) -> dict[str, float]:
        """XLA's costs of one loss-and-gradient step, every rk4 step of the horizon counted."""
        dt = self.settings.dt

        def program(steps: int) -> tuple[Any, tuple[Any, ...], Any]:
            settings = replace(self.settings, horizon=steps * dt, adjoint=False)
            return loss_gradient(*self.objective_and_loss(settings))

        return unrolled_costs(program, round(self.settings.horizon / dt))

    def step_times(self, steps: int) -> list[float]:
        """Wall times (s) of ``steps`` optimizer steps of the run's program after the first."""
        return timed_steps(*self.objective_and_loss(self.settings), steps)[1]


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


def main(argv: Sequence[str] | None = None) -> None:
    parser = benchmark_parser(__spec__.name, __doc__.splitlines()[0], run=True)
    parser.add_argument("--steps", type=int, default=3, help="timed policy steps")
    parser.add_argument(
        "--batches", type=int, nargs="*", default=[], help="batch sizes (default: the run's)"
    )
    invocation = start(parser, argv)
    args = invocation.args
    run = selected_run(args.config, args.where)
    step = PolicyStep(run.spec)
    peak = machine_peak("float32")
    rows = [floor_row(step.with_batch(batch), args.steps, peak) for batch in args.batches or [None]]
    settings = step.settings
    invocation.write(
        NAME, "Policy-step floor", rows, list(rows[0]),
        f"{run_named(args.config, args.where, run)}: {step.system.name}, controller "
        f"{step.controller.name}, batch {settings.batch}, rk4 dt {settings.dt} s over "
        f"{settings.horizon} s, {step.outer_iterations} outer iterations x {settings.iters} "
        "policy steps, on the run's learned model at its widths; the columns are described in "
        "`benchmarks/diagnostics/policy_floor.py`",
        "per_state_ms flat in the batch: the step is compute-bound; falling: fixed costs per "
        "step dominate",
    )  # fmt: skip


if __name__ == "__main__":
    main()
