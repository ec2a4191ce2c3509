# No fault; the EKF carries odometry-bias states (ekf.bias_states;
# core/estimation/include/obsloc/estimation/bias_ekf.hpp): what they cost when there is no bias.
ekf:
  bias_states: true
