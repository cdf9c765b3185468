# expect: experiment.knd: unknown key
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
experiment: {knd: simulate}
