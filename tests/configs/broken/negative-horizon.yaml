# expect: base.options.horizon: expected greater than 0, got -1.0
name: broken
base:
  system: {name: planar}
  options: {horizon: -1.0}
