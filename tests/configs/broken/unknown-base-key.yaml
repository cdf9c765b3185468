# expect: base.tsak: unknown key
name: broken
base:
  system: {name: planar}
  tsak: swingup
