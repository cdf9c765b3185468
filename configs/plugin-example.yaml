# The example third-party plugin (examples/duffing) in a sweep next to a built-in plant:
# 2 systems x 2 constant inputs = 4 runs of the simulate kind, parameters drawn per seed.
#   pip install -e examples/duffing     (make setup does this)
#   phbench sweep configs/plugin-example.yaml --workers 1
#   phbench summary results/plugin-example
name: plugin-example
experiment:
  kind: simulate
base:
  system:
    name: duffing
    parameters: sample
  task: regulation
  backend: {name: torch, dtype: float64}
  options:
    batch: 2
    horizon: 1.0
    dt: 0.01
sweep:
  grid:
    base.system.name: [duffing, torsional]
    base.options.u: [0.0, 0.5]
  seeds: [0]
