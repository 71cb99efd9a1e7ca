nodes: [a]
elements:
  R: {from: a, to: ground, R: 1}
