# Suite v1 task: the two-link elastic pendulum's swing-up (docs/leaderboard.md states the
# protocol). Every built-in controller on the exact plant and co-learned, at the settings of
# configs/paper/two_link-paradigms.yaml (its oes and eb_pbc runs are this task's, the
# neural policy's co-learned runs those of configs/models-two_link.yaml), every controller
# with the same optimizer steps per phi-step: 900 on the exact plant, 300 in each round.
# 3 training seeds, the same 200 test states for every run.
#   phbench sweep configs/suite/v1/two_link-swingup.yaml --results evidence
name: two_link-swingup
output: suite-v1/two_link-swingup
experiment:
  kind: colearn
base:
  system: {name: two_link}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    eta: 1.0e-3
    checkpoints: 100
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
    warmup_states: 128
    model_hidden: 128
    warmup_epochs: 60
sweep:
  grid:
    base.options.controller: [oes, pd_plus, eb_pbc, neural]
  zip:
    - base.options.paradigm: [exact, learned]
      base.options.iters: [900, 300]
  seeds: [0, 1, 2]
