trial:
  duration: 5.0
  dt: 0.02
