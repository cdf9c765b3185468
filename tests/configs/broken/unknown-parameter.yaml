# expect: base.system.parameters.mas: system 'planar' has no parameter 'mas'
name: broken
base:
  system: {name: planar, parameters: {mas: 1.0}}
