# NLOS, severe: 2-s bursts starting at 0.2/s (about 29 % of ranges), each too long by
# a bias uniform in [0.3, 2] m. The estimator as by default (no gate).
faults:
  nlos_burst_rate: 0.2
  nlos_burst_duration: 2.0
  nlos_bias: [0.3, 2.0]
