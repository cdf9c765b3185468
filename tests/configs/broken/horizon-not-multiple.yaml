# expect: base.options.horizon: horizon T=0.12 is not a whole number of steps dt=0.05
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.12, dt: 0.05}
