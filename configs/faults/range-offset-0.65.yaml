# An uncalibrated UWB pair as ref. [16]'s Crazyflies: every range is 1.048 d + 0.65 m.
faults:
  range_scale: 1.048
  range_offset: 0.65
