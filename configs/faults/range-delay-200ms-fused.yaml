# Ranges reach the estimator 200 ms (20 steps) late, time-stamped; the
# estimator fuses them at their own time, 200 ms behind now, and predicts to now
# (estimator.fusion_lag; core/estimation/include/obsloc/estimation/fusion_horizon.hpp).
faults:
  range_delay: 0.2
estimator:
  fusion_lag: 0.2
