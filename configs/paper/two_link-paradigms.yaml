# The four-row paradigm table of the seed README ("Paradigms, two-link swing-up"): standard
# EB-PBC (gain-optimized) and oes, each trained on the exact plant and co-learned with a
# NeuralPH model (warm-up + K = 3 outer iterations), all evaluated on the true plant over
# 200 test states for 5 s: 2 x 2 = 4 runs. The exact-plant runs get as many policy steps as
# the three phi-steps of the co-learned runs together.
# Seed (mean terminal state error / mean total effort): EB-PBC exact 1.6089e-2 / 1617.38;
# EB-PBC learned 1.4147e-2 / 1711.39; OES exact 6.4036e-2 / 1008.33; co-learning
# 1.1773e-1 / 1134.07. Here eta = 1e-3 (the seed's), batch 64, 3 seeds.
#   phbench sweep configs/paper/two_link-paradigms.yaml --results evidence
#   phbench report evidence/two_link-paradigms --by controller,paradigm
name: two_link-paradigms
experiment:
  kind: colearn
base:
  system: {name: two_link}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    eta: 1.0e-3
    checkpoints: 100
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
    warmup_states: 128
    model_hidden: 128
    warmup_epochs: 60
sweep:
  grid:
    base.options.controller: [eb_pbc, oes]
  zip:
    - {base.options.paradigm: [exact, learned], base.options.iters: [900, 300]}
  seeds: [0, 1, 2]
