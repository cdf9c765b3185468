# Paper-scale torsional swing-up: 4 controllers x 2 backends x 2 paradigms (exact plant,
# co-learned model) x 3 seeds = 48 runs (hours; not run in tests). Paper settings: batch
# 512, T = 3 s at dt = 0.02 s, eta = 1e-3, lambda_diss = 1, rho = 1e-3, 200 test states
# over 5 s; NeuralPH 3 hidden layers of 300 (here one width for every network).
#   phbench sweep configs/swingup.yaml
name: swingup
experiment:
  kind: colearn
base:
  system: {name: torsional}
  task: swingup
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
    mix: 0.5
    iters: 500
    batch: 512
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  grid:
    base.options.controller: [oes, pd_plus, eb_pbc, neural]
    base.backend.name: [torch, jax]
    base.options.paradigm: [exact, learned]
  seeds: [0, 1, 2]
