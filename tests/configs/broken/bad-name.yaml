# expect: name: expected a string matching
name: ../escape
base:
  system: {name: planar}
