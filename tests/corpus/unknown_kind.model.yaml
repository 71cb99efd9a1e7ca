nodes: [a]
elements:
  R1: {kind: resistr, from: a, to: ground, R: 1}
