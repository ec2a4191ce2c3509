# Both robots' odometry reports 1.2 times their true speed (flow height error, wheel slip).
faults:
  speed_scale_i: 1.2
  speed_scale_j: 1.2
