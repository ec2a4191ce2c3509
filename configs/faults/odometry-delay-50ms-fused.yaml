# Both robots' velocities reach the estimator 50 ms (5 steps) late, time-stamped; the
# estimator fuses them at their own time, 50 ms behind now, and predicts to now
# (estimator.fusion_lag; core/estimation/include/obsloc/estimation/fusion_horizon.hpp).
faults:
  odometry_delay: 0.05
estimator:
  fusion_lag: 0.05
