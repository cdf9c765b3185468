# expect: base.system.name: unknown system 'pendulum'
name: broken
base:
  system: {name: pendulum}
