nodes: a
