# Departure check: the torsional OES vs PD+ swing-up of configs/paper/torsional-oes-pd.yaml
# at the seed's batch of 512 training initial states (the archive's table trains on 64), at
# the seed's eta = 1e-3, 3 training seeds, the same 200 test states. Does the batch change
# the comparison's verdict? docs/reproducing.md ("Departures") sets its paired comparison
# beside the batch-64 one.
#   phbench sweep configs/torsional-batch512.yaml --results evidence
#   phbench report evidence/torsional-batch512 --by eta --compare controller=oes,pd_plus
name: torsional-batch512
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
    batch: 512
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  zip:
    - base.options.controller: [oes, pd_plus]
      base.options.iters: [500, 60]
      base.options.checkpoints: [50, 20]
  seeds: [0, 1, 2]
