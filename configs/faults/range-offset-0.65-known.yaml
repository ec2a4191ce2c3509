# Ranges 1.048 d + 0.65 m, corrected with that known calibration (calibration:, found offline).
faults:
  range_scale: 1.048
  range_offset: 0.65
calibration:
  range_scale: 1.048
  range_offset: 0.65
