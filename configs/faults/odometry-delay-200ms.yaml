# Both robots' velocities reach the estimator 200 ms (20 steps) late.
faults:
  odometry_delay: 0.2
