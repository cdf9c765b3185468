# expect: base.backend.name: unknown backend 'numpy'
name: broken
base:
  system: {name: planar}
  backend: {name: numpy}
