# A small real sweep of the simulate kind: 2 masses x 2 (input, task) pairs x 2 seeds = 8 runs.
#   phbench validate configs/quick-simulate.yaml
#   phbench sweep configs/quick-simulate.yaml --dry-run
#   phbench sweep configs/quick-simulate.yaml --workers 2
#   phbench summary results/quick-simulate
name: quick-simulate
experiment:
  kind: simulate
base:
  system:
    name: planar
    parameters: {length: 1.0}
  task: swingup
  backend: {name: torch, dtype: float64}
  options:
    batch: 4
    horizon: 2.0
    dt: 0.01
    method: rk4
sweep:
  grid:
    base.system.parameters.mass: [0.5, 1.0]
  zip:
    - base.options.u: [0.0, 0.5]
      base.task: [swingup, regulation]
  seeds: [0, 1]
