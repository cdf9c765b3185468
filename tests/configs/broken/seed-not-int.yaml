# expect: sweep.seeds.1: expected a valid integer, got 1.5
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  seeds: [0, 1.5]
