# Damping ablation (seed README, "Damping ablation, two-link swing-up"): oes with the learned
# damping K*(t, z), K*(z) and a constant K*, trained on the exact plant and evaluated on the
# true plant over 200 test states for 5 s: 3 runs.
# Seed (mean terminal state error / mean int u^2 dt): K*(t, z) 1.9279e-4 / 1178.1;
# K*(z) 5.6659e-4 / 1245.5; constant 1.1668e-3 / 1302.1. Here eta = 1e-3 (the seed's), batch 64, 3 seeds.
# Steps by the convergence rule (`phbench report ... --training`): K*(t, z) and K*(z) converge
# within 1000 steps; the constant K, whose effort still fell at 1000 steps, trains for 2000.
#   phbench sweep configs/paper/two_link-damping.yaml --results evidence
#   phbench report evidence/two_link-damping --by damping
name: two_link-damping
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
    iters: 1000
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  zip:
    - {base.options.damping: [constant, tz, z], base.options.iters: [2000, 1000, 1000]}
  seeds: [0, 1, 2]
