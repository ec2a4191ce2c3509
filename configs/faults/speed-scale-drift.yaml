# Odometry scales starting right and drifting as random walks, 0.02 per sqrt(s) (0.13 after 40 s).
faults:
  scale_walk_std: 0.02
