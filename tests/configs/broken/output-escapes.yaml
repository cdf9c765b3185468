# expect: output: '../elsewhere' is outside the results folder
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
output: ../elsewhere
