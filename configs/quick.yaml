# The main job of `make demo`: a small but real sweep, 2 controllers x 2 seeds = 4 runs.
# Torsional swing-up; each controller is trained on the exact plant (pd_plus: a gain grid,
# then 20 gradient steps; oes: 20 steps of its V* and K* networks, far from converged) and
# evaluated on the true plant over 100 test states for 5 s. Measured here: 218 s with
# --workers 2 on 2 cores.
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
  backend: {name: jax, dtype: float64}
  options:
    controller: pd_plus
    paradigm: exact
    iters: 20
    batch: 32
    horizon: 3.0
    eta: 0.01
    test: 100
    eval_horizon: 5.0
sweep:
  grid:
    base.options.controller: [pd_plus, oes]
  seeds: [0, 1]
