# Ranges reach the estimator 50 ms (5 steps) late and are fused as current.
faults:
  range_delay: 0.05
