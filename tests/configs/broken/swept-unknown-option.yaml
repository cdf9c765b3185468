# expect: sweep.grid.base.options.horizn: unknown key
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  grid: {base.options.horizn: [1.0]}
