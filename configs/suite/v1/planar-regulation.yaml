# Suite v1 task: regulation of the planar pendulum over drawn parameters, co-learned (the
# paper's setting; docs/leaderboard.md states the protocol). Every built-in controller at the
# settings of configs/paper/planar-regulation.yaml (its runs of seeds 0 to 2 are this
# task's), 200 optimizer steps per phi-step. Each run draws its plant from the system's
# parameter distribution (seeded by the run's seed: every controller meets the same plant
# for a seed). The exact paradigm is left out here: on the drawn plant it is the swing-up
# task's setting without the model, and a co-learned regulation run is ~45 minutes on a
# 2-core CPU. 3 training seeds, the same 200 test states for every run.
#   phbench sweep configs/suite/v1/planar-regulation.yaml --results evidence
name: planar-regulation
output: suite-v1/planar-regulation
experiment:
  kind: colearn
base:
  system: {name: planar, parameters: sample}
  task: regulation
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
  seeds: [0, 1, 2]
