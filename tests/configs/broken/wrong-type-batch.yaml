# expect: base.options.batch: expected a valid integer, got '4'
name: broken
base:
  system: {name: planar}
  options: {batch: "4"}
