# Co-learning on the torsional swing-up with the loop's defaults (warm-up on step-excited
# data, K = 3 outer iterations of theta-step + phi-step, 200 policy steps each), against the
# same controller trained on the exact plant for as many policy steps (600): 3 controllers x
# 2 paradigms = 6 runs, each evaluated on the true plant over 200 test states for 5 s at
# eta = 1e-2.
#   phbench sweep configs/colearn-torsional.yaml --workers 2
#   phbench report results/colearn-torsional --by controller,paradigm
#   phbench plot results/colearn-torsional --kind convergence
name: colearn-torsional
experiment:
  kind: colearn
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    eta: 0.01
    test: 200
sweep:
  grid:
    base.options.controller: [oes, pd_plus, eb_pbc]
  zip:
    - {base.options.paradigm: [exact, learned], base.options.iters: [600, 200]}
  seeds: [0]
