# Lower range rate: 10 Hz (a range every 10 steps of 0.01 s).
sim:
  range_period_steps: 10
