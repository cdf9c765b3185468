# expect: experiment.kind: unknown experiment kind 'train'
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
experiment: {kind: train}
