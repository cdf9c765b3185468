# expect: sweep.grid.system.parameters.mass: expected a key under 'base.'
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  grid: {system.parameters.mass: [1.0]}
