# Both robots' gyros report 0.6 times their true yaw rate; the EKF calibrates the gains online.
faults:
  yaw_rate_scale_i: 0.6
  yaw_rate_scale_j: 0.6
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
