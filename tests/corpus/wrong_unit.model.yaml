parameters: {T: 0.8 s}
nodes: [a]
elements:
  C1: {kind: compliance, node: a, C: 1.5 ml}
  R1: {kind: resistor, from: a, to: ground, R: 1}
