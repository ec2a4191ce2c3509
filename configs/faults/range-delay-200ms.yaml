# Ranges reach the estimator 200 ms (20 steps) late and are fused as current.
faults:
  range_delay: 0.2
