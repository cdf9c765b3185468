# expect: output: '/tmp/phbench-elsewhere' is outside the results folder
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
output: /tmp/phbench-elsewhere
