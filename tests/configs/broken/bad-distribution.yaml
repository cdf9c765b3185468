# expect: sweep.random.params.base.options.u: expected 'distribution' one of
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  random:
    n: 2
    params: {base.options.u: {distribution: normal, low: 0.0, high: 1.0}}
