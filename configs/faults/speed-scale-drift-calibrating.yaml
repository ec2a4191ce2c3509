# Drifting odometry scales (0.02 per sqrt(s)); the EKF follows the gains online (ekf.gain_walk_std 0.02).
faults:
  scale_walk_std: 0.02
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
  gain_walk_std: 0.02
