# A small co-learning sweep: 2 controllers x 2 seeds = 4 runs of the learned paradigm on the
# torsional swing-up (small networks, batches and iterations; a few minutes on 2 cores).
#   phbench validate configs/quick-colearn.yaml
#   phbench sweep configs/quick-colearn.yaml --workers 2
#   phbench summary results/quick-colearn
name: quick-colearn
experiment:
  kind: colearn
base:
  system: {name: torsional}
  task: swingup
  backend: {name: torch, dtype: float64}
  options:
    controller: oes
    paradigm: learned
    rounds: 1
    warmup_states: 8
    warmup_epochs: 10
    refit_epochs: 5
    model_hidden: 16
    model_batch: 128
    policy_trajectories: 8
    policy_horizon: 0.6
    hidden: 16
    iters: 10
    batch: 16
    horizon: 1.0
    test: 20
    eval_horizon: 2.0
    record_states: 4
    record_horizon: 0.3
sweep:
  grid:
    base.options.controller: [oes, pd_plus]
  seeds: [0, 1]
