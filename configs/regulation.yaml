# Planar regulation to z* = 0 with the pendulum's parameters (mass, length, input gain)
# drawn per seed from U(0, 2) (`parameters: sample`), optimal EB-PBC on the exact plant and
# co-learned, 5 seeds = 10 runs (paper-scale; not run in tests).
#   phbench sweep configs/regulation.yaml
name: regulation
experiment:
  kind: colearn
base:
  system: {name: planar, parameters: sample}
  task: regulation
  backend: {name: torch, dtype: float64}
  options:
    controller: oes
    rounds: 3
    warmup_states: 512
    warmup_epochs: 200
    refit_epochs: 50
    model_hidden: 300
    model_layers: 3
    policy_trajectories: 128
    policy_horizon: 3.0
    iters: 500
    batch: 512
    horizon: 3.0
    test: 200
sweep:
  grid:
    base.options.paradigm: [exact, learned]
  seeds: [0, 1, 2, 3, 4]
