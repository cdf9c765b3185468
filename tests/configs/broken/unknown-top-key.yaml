# expect: nmae: unknown key
name: broken
base:
  system: {name: planar}
  options: {horizon: 0.1, dt: 0.05}
nmae: typo
