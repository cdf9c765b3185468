# Suite v1 task: the torsional pendulum's swing-up (docs/leaderboard.md states the protocol).
# Every built-in controller on the exact plant and co-learned with the NeuralPH model, at
# the settings of configs/models-torsional.yaml (its oes and neural runs are this task's),
# every controller with the same optimizer steps per phi-step: 600 on the exact plant, 200
# in each co-learning round. 3 training seeds, the same 200 test states for every run.
#   phbench sweep configs/suite/v1/torsional-swingup.yaml --results evidence
name: torsional-swingup
output: suite-v1/torsional-swingup
experiment:
  kind: colearn
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: neural
    paradigm: learned
    eta: 0.01
    iters: 200
    test: 200
sweep:
  grid:
    base.options.controller: [oes, pd_plus, eb_pbc, neural]
  zip:
    - base.options.paradigm: [exact, learned]
      base.options.iters: [600, 200]
  seeds: [0, 1, 2]
