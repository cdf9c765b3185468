# expect: base.system.parameters.mass: system 'planar' parameter 'mass' must be positive (> 0), got -1.0
name: broken
base:
  system: {name: planar, parameters: {mass: -1.0}}
