# expect: base.system.parameters.mass: expected
name: broken
base:
  system: {name: planar, parameters: {mass: heavy}}
