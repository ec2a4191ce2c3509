trial:
  ? {x: 1}
  : 2
