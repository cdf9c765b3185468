# expect: YAML syntax error
name: [unclosed
base: {system: {name: planar}}
