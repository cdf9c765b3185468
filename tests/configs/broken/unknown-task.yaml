# expect: base.task: system 'planar' has no task 'balance'
name: broken
base:
  system: {name: planar}
  task: balance
