parameters:
  T: {value: 0.8}
