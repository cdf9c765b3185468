"""Independent random streams of one run, all derived from the run's one integer seed.

A run's seed drives everything random in training, each purpose from its own stream:

    stream(seed, purpose, *index) = first 63 bits of SeedSequence([seed, PURPOSES[purpose], *index])

so two seeds never share a draw (seed 1 is not "seed 0 shifted by one step", as it would be
with ``seed + k``), and two purposes of one seed never share one either. What a seed
changes (docs/reports.md, "What a seed changes"):

| purpose | what it draws |
|---|---|
| ``controller_init`` | the controller's initial parameters (network weights) |
| ``gain_grid`` | the initial states that score the gain grid of gain controllers |
| ``phi_step`` | the per-phase seed of a policy optimization (index: the phase's iteration) |
| ``policy_batch`` | the batch of training initial states of one optimizer step (index: step) |
| ``model_init`` | the learned model's initial parameters |
| ``warmup_data`` | the initial states of the step-excited warm-up data |
| ``measurement_noise`` | the noise added to recorded data (when asked for) |
| ``policy_data`` | the initial states of the policy-excited rollouts (index: iteration) |
| ``mixture`` | which step-excited trajectories join a theta-step's data (index: iteration) |
| ``validation_split`` | the train/validation split of a model fit |
| ``minibatches`` | the minibatch order of a model fit |
| ``plant_batch`` | the plant of each initial state (``plants: sampled``) |
| ``policy_plants`` | the plants of one randomised optimizer step (index: step) |

The test states of the true-plant evaluation and of a fitted model's evaluation
(``TEST_SEED``) and of the model records (``phbench.policy.records.RECORD_SEED``) are fixed
constants, never
derived from the run's seed: every seed and every controller is scored on the same states,
so comparisons across them are paired. A run's plant parameters drawn from the system's
distribution (``parameters: sample``) come from their own stream of the sweep
(``phbench.sweep.expand``).
"""

from __future__ import annotations

import numpy as np

from phbench.errors import PhbenchError

#: The seed of the fixed test initial states: the true-plant evaluation of a controller
#: (``phbench.policy.evaluation``), its certificate's test episodes (``phbench.certify``), the
#: figure tables (``phbench.experiments.figure_data``) and a fitted model's test rollouts
#: (``phbench.models.study``); disjoint from the run seeds 0, 1, ...
TEST_SEED = 2_000_003

#: The purposes of a run's random streams; the codes are fixed forever (changing one
#: changes every result drawn from it).
PURPOSES: dict[str, int] = {
    "controller_init": 1,
    "gain_grid": 2,
    "phi_step": 3,
    "policy_batch": 4,
    "model_init": 5,
    "warmup_data": 6,
    "measurement_noise": 7,
    "policy_data": 8,
    "mixture": 9,
    "validation_split": 10,
    "minibatches": 11,
    "plant_batch": 12,
    "policy_plants": 13,
}


def stream(seed: int, purpose: str, *index: int) -> int:
    """The integer seed of stream ``purpose`` (and ``index``) of the run seed ``seed``.

    A non-negative integer below 2^63, for ``numpy.random.default_rng`` or any function
    that takes a seed.
    """
    if purpose not in PURPOSES:
        raise PhbenchError(f"unknown random stream {purpose!r}")
    if seed < 0 or any(i < 0 for i in index):
        raise PhbenchError(f"seeds and stream indices must be >= 0, got {seed}, {index}")
    words = np.random.SeedSequence([seed, PURPOSES[purpose], *index]).generate_state(2)
    return int((int(words[0]) << 32 | int(words[1])) >> 1)
