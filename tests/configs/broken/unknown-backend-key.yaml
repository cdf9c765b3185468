# expect: base.backend.dtyp: unknown key
name: broken
base:
  system: {name: planar}
  backend: {name: torch, dtyp: float32}
