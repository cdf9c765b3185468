# Torsional pendulum swing-up, optimal EB-PBC (oes) against PD+ with potential compensation
# (gain grid, then gradient refinement), both trained on the exact plant at the seed's effort
# weight eta = 1e-3, and at eta = 1e-2, evaluated on the true plant over 200 test states for
# 5 s, 5 training seeds each (the same test states for every seed and controller): 20 runs.
# The policy is scored on the true plant every `checkpoints` steps (convergence table).
# Seed: mean effort OES 4.03 vs PD+ 7.10 ("effort" undefined there; ratio 0.57), PD+ gains
# kp = 12.29, kd = 6.30; OES has a slightly larger terminal error.
#   phbench sweep configs/paper/torsional-oes-pd.yaml --results evidence
#   phbench report evidence/torsional-oes-pd --by controller,eta --compare controller=oes,pd_plus
#   phbench plot evidence/torsional-oes-pd --kind phase,potential,damping,distributions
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
  grid:
    base.options.eta: [1.0e-3, 1.0e-2]
  zip:
    - base.options.controller: [oes, pd_plus]
      base.options.iters: [500, 60]
      base.options.checkpoints: [50, 20]
  seeds: [0, 1, 2, 3, 4]
