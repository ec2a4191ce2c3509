# With odometry-bias states in the EKF (ekf.bias_states; core/estimation/include/obsloc/estimation/bias_ekf.hpp).
# Constant odometry biases: 0.2 m/s per axis (opposite on the two robots) and
# 0.02 rad/s on robot j's yaw rate.
faults:
  velocity_bias_i: [0.2, -0.2, 0.0]
  velocity_bias_j: [-0.2, 0.2, 0.02]
ekf:
  bias_states: true
