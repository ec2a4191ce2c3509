ekf:
  gating: true
  gate_chi2: 6.63
