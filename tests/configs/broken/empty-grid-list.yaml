# expect: sweep.grid.base.options.u: expected a non-empty list of values
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  grid: {base.options.u: []}
