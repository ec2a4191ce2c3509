# Both robots' odometry reports 1.2 times their true speed; the EKF calibrates the gains online.
faults:
  speed_scale_i: 1.2
  speed_scale_j: 1.2
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
