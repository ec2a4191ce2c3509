# Speed odometry x 1.2 on both robots, undone by the known gain (calibration:, found offline).
faults:
  speed_scale_i: 1.2
  speed_scale_j: 1.2
calibration:
  speed_gain_i: 0.8333333333333334
  speed_gain_j: 0.8333333333333334
