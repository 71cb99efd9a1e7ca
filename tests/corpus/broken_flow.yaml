nodes: [a, b
elements: {}
