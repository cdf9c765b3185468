# expect: base.options.controller: unknown controller 'oess' (known:
name: broken
experiment: {kind: policy}
base:
  system: {name: torsional}
  options: {controller: oess}
