# No fault; the EKF calibrates the sensors online (ekf.calibration_states): what the remedy costs.
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
