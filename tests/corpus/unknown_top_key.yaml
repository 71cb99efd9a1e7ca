nodes: [a]
elemnts:
  R: {kind: resistor, from: a, to: ground}
