# Without the bank restart (on by default; none-norestart.yaml).
# NLOS, severe: 2-s bursts starting at 0.2/s (about 29 % of ranges), each too long by
# a bias uniform in [0.3, 2] m. The EKF's Mahalanobis gate is on.
# Without the gate (nlos-long-nogate.yaml) the biased ranges pull the estimate off.
faults:
  nlos_burst_rate: 0.2
  nlos_burst_duration: 2.0
  nlos_bias: [0.3, 2.0]
ekf:
  gating: true   # chi-square(1) gate, ekf.gate_chi2 = 10.83 (99.9 %)
estimator:
  restart_median_nis: 0.0   # never restart
