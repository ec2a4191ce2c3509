# Both robots' odometry reports 0.8 times their true speed; the EKF calibrates the gains online.
faults:
  speed_scale_i: 0.8
  speed_scale_j: 0.8
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
