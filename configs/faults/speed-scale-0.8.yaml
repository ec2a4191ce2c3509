# Both robots' odometry reports 0.8 times their true speed (flow height error, wheel slip).
faults:
  speed_scale_i: 0.8
  speed_scale_j: 0.8
