# expect: sweep.random.params.base.options.u.uniform: expected low < high
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  random:
    n: 2
    params: {base.options.u: {distribution: uniform, low: 2.0, high: 1.0}}
