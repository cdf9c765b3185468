# Suite v1 task: the planar pendulum's swing-up (docs/leaderboard.md states the protocol).
# Every built-in controller on the exact plant and co-learned, at the settings of
# configs/paper/planar-swingup.yaml (its oes runs of seeds 0 to 2 are this task's), 200
# optimizer steps per phi-step for every controller. 3 training seeds, the same 200 test
# states for every run.
#   phbench sweep configs/suite/v1/planar-swingup.yaml --results evidence
name: planar-swingup
output: suite-v1/planar-swingup
experiment:
  kind: colearn
base:
  system: {name: planar}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    eta: 1.0e-3
    iters: 200
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
    checkpoints: 50
sweep:
  grid:
    base.options.controller: [oes, pd_plus, eb_pbc, neural]
    base.options.paradigm: [exact, learned]
  seeds: [0, 1, 2]
