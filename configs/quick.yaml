# The main job of `make demo`: a small but real sweep, 2 controllers x 2 seeds = 4 runs.
# Torsional swing-up at eta = 1e-2; each controller is trained on the exact plant (pd_plus:
# a gain grid, then 30 gradient steps; oes: 200 steps of its V* and K* networks; batch 64)
# and evaluated on the true plant over 100 test states for 5 s.
#   phbench validate configs/quick.yaml
#   phbench sweep configs/quick.yaml
#   phbench summary results/quick
#   phbench plot results/quick      # figures: results/quick/figures
#   phbench report results/quick    # tables and report.md: results/quick/report
name: quick
experiment:
  kind: policy
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: pd_plus
    paradigm: exact
    iters: 30
    batch: 64
    horizon: 3.0
    eta: 0.01
    test: 100
    eval_horizon: 5.0
sweep:
  zip:
    - {base.options.controller: [pd_plus, oes], base.options.iters: [30, 200]}
  seeds: [0, 1]
