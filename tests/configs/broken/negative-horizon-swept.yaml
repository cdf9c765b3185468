# expect: sweep.grid.base.options.horizon: expected greater than 0, got -1.0
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  grid: {base.options.horizon: [1.0, -1.0]}
