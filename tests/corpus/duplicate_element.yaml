nodes: [a]
elements:
  R: {kind: resistor, from: a, to: ground}
  R: {kind: resistor, from: ground, to: a}
