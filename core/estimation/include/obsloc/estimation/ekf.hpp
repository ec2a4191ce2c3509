// The relative EKF (paper eq. 3-4): estimates x = [x_ij, y_ij, psi_ij] from both robots'
// measured velocities and yaw rates (prediction) and measurements such as the range (update).
#pragma once

#include <Eigen/Core>

#include "obsloc/estimation/measurement.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

struct EkfParams {
  State initial_state = State::Zero();
  Eigen::Vector3d P0_diag{10.0, 10.0, 0.1};  // variances
  double velocity_std = 0.25;                // m/s, each robot's vx, vy (std)
  double yaw_rate_std = 0.01;                // rad/s (std)
  double range_std = 0.1;                    // m (std)
  bool gating = false;                       // Mahalanobis gate on ranges
  double gate_chi2 = 10.83;                  // NIS threshold (chi-square, 1 dof)
  // Odometry-bias states (bias_ekf.hpp): off = the paper's three-state filter.
  bool bias_states = false;
  double bias_velocity_std = 0.1;        // m/s, prior std of the relative velocity bias
  double bias_yaw_rate_std = 0.01;       // rad/s, prior std of the relative yaw-rate bias
  double bias_velocity_walk_std = 0.01;  // m/s per sqrt(s): how fast it may drift
  double bias_yaw_rate_walk_std = 0.001; // rad/s per sqrt(s)
};

// Q: the covariance of the six measured inputs [vix, viy, ri, vjx, vjy, rj] (eq. 3).
Eigen::Matrix<double, 6, 6> input_noise_covariance(const EkfParams& params);

class RelativeEkf {
 public:
  explicit RelativeEkf(const EkfParams& params);

  void reset(const State& x, const Covariance& P);

  // Eq. 3: x <- x + f(x, u) dt; P <- A P A^T + B Q B^T, with Q on the six inputs.
  void predict(const Input& u_measured, double dt);

  // Eq. 4 for one measurement (the range of eq. 2, range_measurement.hpp, or any other);
  // Joseph-form covariance update.
  MeasurementUpdate update(const Measurement& z);

  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_; }
  const EkfParams& params() const { return params_; }

 private:
  EkfParams params_;
  Eigen::Matrix<double, 6, 6> Q_;  // input noise covariance
  State x_;
  Covariance P_;
};

}  // namespace obsloc
