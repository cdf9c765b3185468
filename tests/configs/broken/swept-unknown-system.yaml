# expect: sweep.grid.base.system.name: unknown system 'pendulum'
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  grid: {base.system.name: [planar, pendulum]}
