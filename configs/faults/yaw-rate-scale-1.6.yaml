# Both robots' gyros report 1.6 times their true yaw rate (the paper's robots hold their heading, r = 0).
faults:
  yaw_rate_scale_i: 1.6
  yaw_rate_scale_j: 1.6
