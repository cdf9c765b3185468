# Two-link elastic pendulum swing-up to (pi, 0, 0, 0), oes against the gain-optimized
# standard EB-PBC (compensates gravity and springs, quadratic potential), both trained on the
# exact plant and evaluated on the true plant over 200 test states for 5 s: 2 runs.
# Seed: mean total effort 1129.07 vs 1646.14 (-31.4 %), mean terminal position error
# 2.83e-2 vs 3.72e-3 (LaTeX: 32.62 vs 43.04, -24 %; EB-PBC kp = [28.9, 12.8],
# kd = [20.42, 0.96]). Here eta = 1e-3 (the seed's), batch 64, 3 seeds.
#   phbench sweep configs/paper/two_link-oes-ebpbc.yaml --results evidence
#   phbench report evidence/two_link-oes-ebpbc --by controller
#   phbench plot evidence/two_link-oes-ebpbc --kind potential,distributions,phase
name: two_link-oes-ebpbc
experiment:
  kind: policy
base:
  system: {name: two_link}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    paradigm: exact
    eta: 1.0e-3
    checkpoints: 100
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  zip:
    - {base.options.controller: [oes, eb_pbc], base.options.iters: [1000, 60]}
  seeds: [0, 1, 2]
