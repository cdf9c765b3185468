# expect: sweep.zip.0.base.options.u: already swept by sweep.grid.base.options.u
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  grid: {base.options.u: [0.0, 1.0]}
  zip:
    - base.options.u: [0.0, 0.5]
