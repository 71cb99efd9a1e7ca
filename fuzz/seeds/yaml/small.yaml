name: x
parameters: {T: 0.8 s}
nodes: [a]
elements:
  C: {kind: compliance, node: a, C: 1, init: {P: 1}}
metrics: {pressures: [a]}
transforms:
  - resect: {element: C}
