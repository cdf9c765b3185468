# expect: sweep.random.samples: unknown key
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  random:
    n: 2
    samples: 3
    params: {base.options.u: {distribution: uniform, low: 0.0, high: 1.0}}
