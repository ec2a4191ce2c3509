# Ranges 1.048 d + 0.65 m; the EKF calibrates the offset (and the speed gains) online; the scale
# cannot be told apart from a common speed gain (calibration_model.hpp) and ends up in the gains.
faults:
  range_scale: 1.048
  range_offset: 0.65
ekf:
  calibration_states: true  # core/estimation/include/obsloc/estimation/calibrating_ekf.hpp
