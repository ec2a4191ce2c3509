# NLOS, moderate: 0.5-s bursts starting at 0.1/s (about 5 % of ranges), each too long
# by a bias uniform in [0.3, 2] m. The estimator as by default (no gate).
faults:
  nlos_burst_rate: 0.1
  nlos_burst_duration: 0.5
  nlos_bias: [0.3, 2.0]
