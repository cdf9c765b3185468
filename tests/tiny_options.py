"""The one set of toy run sizes the tests share (importable as ``tiny_options`` with tests/
on the path): a test overrides only what it is about.

``POLICY``: a ``policy`` run of 2 optimizer steps of 2 initial states over 0.2 s, 8 test
episodes of 0.4 s and no stability certificate (tests/test_certify.py covers it), for any
controller: options that only some controllers read (``hidden``, ``gain_grid``) are left at
their defaults, since a sweep refuses an option that no run reads (the gain grid follows
the run's size: 4 x 3 points on 8 states here). ``COLEARN``: the same policy in one co-learning
round with a warm-up of 2 trajectories and 8-unit models. ``FIT``: a ``fit`` run of 2
epochs on 2 trajectories with 4-unit networks.
"""

from __future__ import annotations

from typing import Any

POLICY: dict[str, Any] = {
    "iters": 2,
    "batch": 2,
    "horizon": 0.2,
    "test": 8,
    "eval_horizon": 0.4,
    "record_states": 1,
    "record_horizon": 0.1,
    "saved_trajectories": 4,
    "certificate": False,
}
#: one co-learning run: oes, a learned model, one outer iteration
COLEARN: dict[str, Any] = POLICY | {
    "controller": "oes",
    "rounds": 1,
    "warmup_states": 2,
    "warmup_epochs": 2,
    "refit_epochs": 2,
    "model_hidden": 8,
    "model_batch": 64,
    "policy_trajectories": 2,
    "policy_horizon": 0.3,
}
FIT: dict[str, Any] = {
    "trajectories": 2,
    "epochs": 2,
    "batch_size": 16,
    "potential_hidden": [4],
    "input_hidden": [4],
    "eval_states": 3,
    "eval_horizon": 0.5,
}
