# Both robots' gyros report 1.6 times their true yaw rate; the EKF calibrates the gains online.
faults:
  yaw_rate_scale_i: 1.6
  yaw_rate_scale_j: 1.6
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
