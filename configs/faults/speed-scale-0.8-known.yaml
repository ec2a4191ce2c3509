# Speed odometry x 0.8 on both robots, undone by the known gain (calibration:, found offline).
faults:
  speed_scale_i: 0.8
  speed_scale_j: 0.8
calibration:
  speed_gain_i: 1.25
  speed_gain_j: 1.25
