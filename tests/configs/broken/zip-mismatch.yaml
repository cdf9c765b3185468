# expect: sweep.zip.0: expected lists of equal length
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
sweep:
  zip:
    - base.options.u: [0.0, 0.5]
      base.task: [swingup]
