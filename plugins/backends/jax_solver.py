"""The ODE solver of the JAX backend: ``diffrax.diffeqsolve`` for phbench's two methods.

``rk4`` is a diffrax explicit Runge-Kutta solver with Kutta's 3/8 tableau (the same as
torchdiffeq's ``rk4``; see ``phbench.RK4_TABLEAU``), stepping exactly on the requested grid
(``diffrax.StepTo``); ``dopri5`` is ``diffrax.Dopri5`` with a PID step-size controller;
``adjoint=True`` uses ``diffrax.BacksolveAdjoint``, otherwise gradients backpropagate
through the solver (``RecursiveCheckpointAdjoint``). ``checkpoint_steps=S`` integrates the
grid in segments of S rk4 steps, one ``diffeqsolve`` each: a ``lax.scan`` over the whole
segments whose body is under ``jax.checkpoint`` (remat), then the shorter last segment, also
under ``jax.checkpoint``. The backward pass keeps each segment's first state and recomputes
the segment's steps from it. Backpropagation through one ``diffeqsolve`` already keeps only
each step's state and recomputes the step (a checkpoint per step), so the segments save
little memory here: they are the same option as torch's, where they do.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np

from phbench import RK4_TABLEAU, Method


@cache
def _rk4_solver_class() -> type:
    """A diffrax ERK solver with Kutta's 3/8 tableau (built on first use)."""
    import diffrax

    three_eighths = diffrax.ButcherTableau(
        c=np.asarray(RK4_TABLEAU["c"][1:]),
        b_sol=np.asarray(RK4_TABLEAU["b"]),
        b_error=np.zeros(4),
        a_lower=tuple(np.asarray(row) for row in RK4_TABLEAU["a"]),
    )

    class ThreeEighthsRK4(diffrax.AbstractERK):
        """Kutta's 3/8 rule: fourth order, four stages, no embedded error estimate."""

        tableau = three_eighths
        interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

        def order(self, terms: Any) -> int:
            del terms
            return 4

    return ThreeEighthsRK4


def solve(
    f: Callable[[Any, Any, Any], Any],
    z0: Any,
    t: Any,
    *,
    args: Any,
    method: Method,
    rtol: float,
    atol: float,
    adjoint: bool,
    checkpoint_steps: int | None = None,
) -> Any:
    """z at the times ``t`` (T,), shape (T, *z0.shape), of dz/dt = f(t, z, args) from ``z0``
    at t[0] (s), by ``method`` (a checked ``phbench.Method``; ``rtol`` and ``atol`` for
    ``dopri5``), gradients by backsolve when ``adjoint``, through recomputed segments of
    ``checkpoint_steps`` rk4 steps when given (checked; see the module)."""
    if checkpoint_steps is not None:
        return _checkpointed_rk4(f, z0, t, args, checkpoint_steps)
    import diffrax
    import equinox

    fixed = method == "rk4"
    if fixed:
        solver = _rk4_solver_class()()
        controller = diffrax.StepTo(ts=t)
        max_steps = len(t)
        # The backsolve runs backwards over each interval of ts in turn, where
        # StepTo(ts) (increasing, from t0 to t1) does not apply: there one constant
        # step as long as the horizon, clipped to the interval, is one rk4 step per
        # interval, as on the forward pass.
        backward = {"stepsize_controller": diffrax.ConstantStepSize(), "dt0": t[0] - t[-1]}
    else:
        solver = diffrax.Dopri5()
        controller = diffrax.PIDController(rtol=rtol, atol=atol)
        max_steps = 1_000_000
        backward = {}
    if adjoint:
        # the backsolve differentiates through the term's arrays and args only: values
        # the field closes over (parameters traced by the caller) become the term's
        f = equinox.filter_closure_convert(f, t[0], z0, args)
    solution = diffrax.diffeqsolve(
        diffrax.ODETerm(f),
        solver,
        t0=t[0],
        t1=t[-1],
        dt0=None,
        y0=z0,
        args=args,
        saveat=diffrax.SaveAt(ts=t),
        stepsize_controller=controller,
        adjoint=(
            diffrax.BacksolveAdjoint(**backward)
            if adjoint
            # rk4 keeps every step for the backward pass (no recomputation: its step count
            # is known); dopri5 lets diffrax choose its checkpoints
            else diffrax.RecursiveCheckpointAdjoint(checkpoints=max_steps if fixed else None)
        ),
        max_steps=max_steps,
    )
    return solution.ys


def _checkpointed_rk4(
    f: Callable[[Any, Any, Any], Any], z0: Any, t: Any, args: Any, length: int
) -> Any:
    """z at the times ``t`` (T,), shape (T, *z0.shape), by rk4 in segments of ``length``
    steps, each under ``jax.checkpoint`` (see the module)."""
    import jax
    import jax.numpy as jnp

    def segment(z: Any, times: Any) -> tuple[Any, Any]:
        states = solve(  # rk4 reads no tolerances
            f, z, times, args=args, method="rk4", rtol=0.0, atol=0.0, adjoint=False
        )
        return states[-1], states[1:]

    recomputed = jax.checkpoint(segment)
    whole, rest = divmod(t.shape[0] - 1, length)
    windows = np.arange(whole)[:, None] * length + np.arange(length + 1)  # (whole, S + 1)
    z, states = jax.lax.scan(recomputed, z0, t[windows])
    parts = [z0[None], jnp.reshape(states, (whole * length, *z0.shape))]
    if rest:
        parts.append(recomputed(z, t[whole * length :])[1])
    return jnp.concatenate(parts)
