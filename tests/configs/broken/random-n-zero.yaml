# expect: sweep.random.n: expected greater than or equal to 1, got 0
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  random:
    n: 0
    params: {base.options.u: {distribution: uniform, low: 0.0, high: 1.0}}
