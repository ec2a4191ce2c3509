# Without the bank restart (on by default; none-norestart.yaml).
# NLOS, moderate: 0.5-s bursts starting at 0.1/s (about 5 % of ranges), each too long
# by a bias uniform in [0.3, 2] m. The EKF's Mahalanobis gate is on.
# Without the gate (nlos-short-nogate.yaml) the biased ranges pull the estimate off.
faults:
  nlos_burst_rate: 0.1
  nlos_burst_duration: 0.5
  nlos_bias: [0.3, 2.0]
ekf:
  gating: true   # chi-square(1) gate, ekf.gate_chi2 = 10.83 (99.9 %)
estimator:
  restart_median_nis: 0.0   # never restart
