# expect: base.backend.dtype: expected 'float32' or 'float64', got 'float16'
name: broken
base:
  system: {name: planar}
  backend: {name: torch, dtype: float16}
