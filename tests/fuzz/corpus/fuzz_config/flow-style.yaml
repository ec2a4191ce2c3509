estimator: {kind: single}
nmpc: {horizon: 25, x_lower: [-5, -5, -10]}
