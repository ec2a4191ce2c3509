// The relative EKF (paper eq. 3-4): estimates x = [x_ij, y_ij, psi_ij] from both robots'
// measured velocities and yaw rates (prediction) and measurements such as the range (update).
#pragma once

#include <Eigen/Core>

#include "obsloc/config/defaults.hpp"
#include "obsloc/estimation/measurement.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// The `ekf:` section of default.yaml.
struct EkfParams {
  State initial_state{defaults::ekf::initial_state.data()};
  Eigen::Vector3d P0_diag{defaults::ekf::P0_diag.data()};  // variances
  double velocity_std = defaults::ekf::velocity_std;  // m/s, each robot's vx, vy (std)
  double yaw_rate_std = defaults::ekf::yaw_rate_std;  // rad/s (std)
  double range_std = defaults::ekf::range_std;        // m (std)
  bool gating = defaults::ekf::gating;                // Mahalanobis gate on ranges
  double gate_chi2 = defaults::ekf::gate_chi2;        // NIS threshold (chi-square, 1 dof)
  // Odometry-bias states (bias_ekf.hpp): off = the paper's three-state filter.
  bool bias_states = defaults::ekf::bias_states;
  // m/s, prior std of the relative velocity bias
  double bias_velocity_std = defaults::ekf::bias_velocity_std;
  // rad/s, the relative yaw-rate bias's
  double bias_yaw_rate_std = defaults::ekf::bias_yaw_rate_std;
  // m/s per sqrt(s): its drift
  double bias_velocity_walk_std = defaults::ekf::bias_velocity_walk_std;
  double bias_yaw_rate_walk_std = defaults::ekf::bias_yaw_rate_walk_std;  // rad/s per sqrt(s)
  // Sensor-calibration states (calibrating_ekf.hpp): off = the paper's three-state filter.
  bool calibration_states = defaults::ekf::calibration_states;
  double speed_gain_std = defaults::ekf::speed_gain_std;        // prior std of each speed gain
  double yaw_rate_gain_std = defaults::ekf::yaw_rate_gain_std;  // and of each yaw-rate gain
  double range_offset_std = defaults::ekf::range_offset_std;    // m
  double gain_walk_std = defaults::ekf::gain_walk_std;          // 1/sqrt(s)
  double range_offset_walk_std = defaults::ekf::range_offset_walk_std;  // m per sqrt(s)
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
