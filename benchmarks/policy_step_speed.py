"""Speed of one ``oes`` policy-training step: the autodiff formulation vs the current one.

One optimizer step of ``phbench.policy.training`` (torsional swing-up on the exact plant,
rk4, dt 0.02 s, horizon 3 s, eta 1e-2, dissipation regularizer on) is timed for

- ``reference``: the previous ``oes`` (dV*/dq by the backend's autodiff inside the field,
  passive output from grad H, dH_d/dt = grad H_d . f by autodiff with u recomputed), and
- ``current``: ``plugins.controllers.oes`` (forward tangents, dH/dp = M^-1 p, dH_d/dt from
  the power balance),

alternating in one process so the load of the machine affects both alike. JAX steps are
the jitted optimizer update (the first, compiling call is reported apart; the number of
traces is counted to show the step is traced once); torch runs on one thread.

Usage::

    python -m benchmarks.policy_step_speed [--backends jax torch] [--batches 64 256]
        [--steps 3] [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.common import machine_summary, markdown_table, provenance, write_markdown
from phbench import PortHamiltonian, default_registry
from phbench.control_helpers import left_pseudo_inverse_apply
from phbench.controller import split_constants
from phbench.nn import tree_map
from phbench.optim import OptimizerSettings
from phbench.policy.costs import CostSettings
from phbench.policy.training import PolicyObjective, PolicySettings
from plugins.controllers.oes import OptimalEnergyShaping


class ReferenceOES(OptimalEnergyShaping):
    """The previous ``oes``: autodiff of V* and H inside the field and in dH_d/dt."""

    def control(self, t: Any, z: Any, params: Any, ph: PortHamiltonian, task: Any) -> Any:
        xp = ph.xp
        q, p = ph.split(z)
        dvs_dq = ph.backend.grad(lambda x: self.added_potential(x, params, ph), q)
        grad_vs = xp.concat([dvs_dq, xp.zeros_like(p)], axis=-1)
        f_transpose = xp.matrix_transpose(ph.system_matrix(q))
        shaping = -left_pseudo_inverse_apply(
            xp, ph.full_input_matrix(q), (f_transpose @ grad_vs[:, :, None])[:, :, 0]
        )
        return shaping - self.damping_gains(t, z, params, ph) * ph.passive_output(z)

    def desired_energy_rate(self, t: Any, z: Any, params: Any, ph: Any, task: Any) -> Any:
        grad_hd = ph.backend.grad(lambda x: self.desired_energy(x, params, ph, task), z)
        field = ph.dynamics(z, self.control(t, z, params, ph, task))
        return ph.xp.sum(grad_hd * field, axis=-1)


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--backends", nargs="+", default=["jax", "torch"])
    parser.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--steps", type=int, default=3, help="timed steps per variant")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    return parser.parse_args(argv)


def time_steps(backend: str, batch: int, steps: int) -> list[dict[str, Any]]:
    registry = default_registry()
    ph = PortHamiltonian(registry.system("torsional"), registry.backend(backend))
    task = ph.system.task("swingup")
    settings = PolicySettings(
        horizon=3.0,
        batch=batch,
        iters=steps,
        optimizer=OptimizerSettings(lr=5e-3),
        cost=CostSettings(eta=1e-2),
    )
    runs = {}
    for label, kind in (("reference", ReferenceOES), ("current", OptimalEnergyShaping)):
        controller = kind()
        params, constants = split_constants(
            controller, controller.init_params(np.random.default_rng(0), ph, task)
        )
        fixed = tree_map(ph.backend.asarray, constants)
        objective = PolicyObjective(controller, ph, task, settings)
        traces = [0]

        def loss(
            params: Any, z0: Any, objective: Any = objective, traces: Any = traces, fixed=fixed
        ) -> Any:
            traces[0] += 1  # runs only while JAX traces
            return objective.loss({**params, **fixed}, z0)

        optimizer = ph.backend.optimizer(loss, ph.backend.parameters(params), settings.optimizer)
        start = time.perf_counter()
        first_loss = optimizer.step(objective.initial_states(0))
        runs[label] = {
            "optimizer": optimizer,
            "objective": objective,
            "first_s": time.perf_counter() - start,
            "first_loss": first_loss,
            "times": [],
            "traces": traces,
        }
    for k in range(1, steps + 1):  # alternate the variants
        for run in runs.values():
            z0 = run["objective"].initial_states(k)
            start = time.perf_counter()
            run["optimizer"].step(z0)
            run["times"].append(time.perf_counter() - start)
    rows = []
    reference = float(np.median(runs["reference"]["times"]))
    for label, run in runs.items():
        median = float(np.median(run["times"]))
        rows.append(
            {
                "backend": backend,
                "batch": batch,
                "variant": label,
                "first_step_s": run["first_s"],
                "median_step_s": median,
                "speedup": reference / median,
                "traces": run["traces"][0] if backend == "jax" else "",
                "first_loss": run["first_loss"],
            }
        )
        print(rows[-1], flush=True)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    torch.set_num_threads(1)
    machine = provenance()
    rows = [
        row
        for backend in args.backends
        for batch in args.batches
        for row in time_steps(backend, batch, args.steps)
    ]
    columns = ("backend", "batch", "variant", "first_step_s", "median_step_s", "speedup", "traces")
    table = markdown_table(
        columns,
        [[f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in columns] for r in rows],
    )
    command = "python -m benchmarks.policy_step_speed " + shlex.join(
        sys.argv[1:] if argv is None else argv
    )
    notes = (
        f"- command: `{command}`\n"
        "- one oes optimizer step, torsional swing-up, exact plant, float64 CPU, rk4 dt 0.02 s, "
        f"horizon 3 s, eta 1e-2, dissipation regularizer on; median of {args.steps} steps after "
        "the first (compiling) one, the two variants alternating; torch on 1 thread. "
        "`traces`: times JAX traced the loss (1 = the step compiled once)."
    )
    stem = f"policy-step-speed-{machine['date']}-{machine['host']}"
    write_markdown(
        args.out / f"{stem}.md", "oes policy-step speed", [machine_summary(machine), notes, table]
    )
    print(f"wrote {args.out / stem}.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
