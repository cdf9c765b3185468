# expect: base.options.horizn: unknown key
name: broken
base:
  system: {name: planar}
  options: {horizn: 1.0}
