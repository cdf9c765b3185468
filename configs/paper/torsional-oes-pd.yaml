# Torsional pendulum swing-up, optimal EB-PBC (oes) against PD+ with potential compensation
# (gain grid, then gradient refinement), both trained on the exact plant at the seed's effort
# weight eta = 1e-3 and evaluated on the true plant over 200 test states for 5 s: 2 runs.
# Seed: mean effort OES 4.03 vs PD+ 7.10 ("effort" undefined there; ratio 0.57), PD+ gains
# kp = 12.29, kd = 6.30; OES has a slightly larger terminal error.
#   phbench sweep configs/paper/torsional-oes-pd.yaml
#   phbench report results/torsional-oes-pd --by controller
#   phbench plot results/torsional-oes-pd --kind phase,potential,damping,distributions
name: torsional-oes-pd
experiment:
  kind: policy
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    paradigm: exact
    eta: 1.0e-3
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  zip:
    - {base.options.controller: [oes, pd_plus], base.options.iters: [500, 60]}
  seeds: [0]
