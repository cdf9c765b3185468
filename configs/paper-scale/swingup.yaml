# The paper-scale torsional swing-up, for a GPU per worker or a cluster: 4 controllers x
# 2 backends x 2 paradigms (exact plant, co-learned model) x 3 seeds = 48 runs (not run in
# tests). Paper settings: batch 512, T = 3 s at dt = 0.02 s, eta = 1e-3, lambda_diss = 1,
# rho = 1e-3, 200 test states over 5 s; NeuralPH 3 hidden layers of 300 (here one width for
# every network). torch in float64, jax in float32 as in every archived config; the gain
# controllers (pd_plus, eb_pbc) take 60 policy steps per phi-step, as in configs/paper/.
# Training rollouts are backpropagated through segments of 10 rk4 steps that the backward
# pass recomputes (checkpoint_steps: torch keeps one segment's intermediates, not 150
# steps'; docs/sweep.md). Its calibrated time on a 2-core CPU, and why its co-learned runs
# are out of reach there: benchmarks/README.md, "The headline sweep". The same study at a
# laptop's scale: configs/swingup.yaml.
#   phbench sweep configs/paper-scale/swingup.yaml --dry-run --estimate
# On a GPU: set base.backend.device (torch: cuda, jax: gpu) in a copy of this file.
name: swingup-paper-scale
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
    checkpoint_steps: 10
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  grid:
    base.options.paradigm: [exact, learned]
  zip:
    - base.options.controller: [oes, pd_plus, eb_pbc, neural]
      base.options.iters: [500, 60, 60, 500]
    - base.backend.name: [torch, jax]
      base.backend.dtype: [float64, float32]
  seeds: [0, 1, 2]
