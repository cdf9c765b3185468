# Effort vs accuracy: the torsional swing-up trained on the exact plant at five effort
# weights eta, oes against pd_plus (gain grid, then gradient refinement): 2 x 5 = 10 runs.
# Each point of a front is one run: mean int u^2 dt against mean terminal error on 200 test
# states of the true plant over 5 s. Measured here: see docs/controllers.md.
#   phbench sweep configs/eta-front.yaml --workers 2
#   phbench report results/eta-front --by controller,eta
#   phbench plot results/eta-front --kind front,sensitivity
name: eta-front
experiment:
  kind: policy
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    paradigm: exact
    iters: 300
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  grid:
    base.options.controller: [oes, pd_plus]
    base.options.eta: [1.0e-4, 1.0e-3, 1.0e-2, 3.0e-2, 1.0e-1]
  seeds: [0]
