# Every built-in controller trained once on the exact torsional plant (swing-up) at two
# effort weights: oes and neural for 60 policy steps, the gain controllers pd_plus and
# eb_pbc from the gain grid then 30 steps; batch 64 over a 3 s horizon, evaluated on the
# true plant over the 200 test states for 5 s. One seed: a smoke test of every controller,
# not a comparison (configs/paper/torsional-oes-pd.yaml compares oes with pd_plus over
# 5 seeds). On this plant eb_pbc and pd_plus are the same law.
#   phbench sweep configs/studies/policy-training.yaml
#   phbench report results/policy-training --by controller,eta
name: policy-training
experiment:
  kind: policy
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    paradigm: exact
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  grid:
    base.options.eta: [1.0e-2, 1.0e-3]
  zip:
    - base.options.controller: [oes, pd_plus, eb_pbc, neural]
      base.options.iters: [60, 30, 30, 60]
  seeds: [0]
