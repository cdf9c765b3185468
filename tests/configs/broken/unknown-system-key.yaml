# expect: base.system.parameter: unknown key (expected one of: name, parameters)
name: broken
base:
  system: {name: planar, parameter: {mass: 1.0}}
