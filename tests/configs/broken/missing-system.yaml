# expect: base.system: required key is missing
name: broken
base:
  task: swingup
