# Lower range rate: 50 Hz (a range every 2 steps of 0.01 s).
sim:
  range_period_steps: 2
