# Both robots' velocities reach the estimator 50 ms (5 steps) late.
faults:
  odometry_delay: 0.05
