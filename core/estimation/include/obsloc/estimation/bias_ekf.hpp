// The relative EKF with odometry-bias states: z = [x_ij, y_ij, psi_ij, b_x, b_y, b_psi],
// where b is what the two robots' odometry biases add to the relative motion, expressed in
// i's frame (eq. 1 is linear in the velocities: a bias b_i on robot i's and b_j on j's
// measured [vx, vy, r] adds -f_u(x) [b_i; b_j] to xdot). The model:
//   xdot = f(x, u_measured) + b   (eq. 1),   bdot = white noise (a slow random walk),
// predicted with eq. 3 and updated with the range of eq. 2, whose Jacobian is zero on b.
// b is constant while the relative yaw is; the walk lets it follow a slow change.
// The interface is RelativeEkf's: state() and covariance() are the [x, y, psi] part.
#pragma once

#include <Eigen/Core>

#include "obsloc/estimation/ekf.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

class BiasAugmentedEkf {
 public:
  using Vector6 = Eigen::Matrix<double, 6, 1>;
  using Matrix6 = Eigen::Matrix<double, 6, 6>;

  explicit BiasAugmentedEkf(const EkfParams& params);

  // The pose part with its covariance; the bias starts at zero with its prior.
  void reset(const State& x, const Covariance& P);

  // Eq. 3 on z: x <- x + (f(x, u) + b) dt, b <- b; P <- A P A^T + B Q B^T + Q_b dt.
  void predict(const Input& u_measured, double dt);

  // Eq. 4 for one measurement of the pose part (H = [dh/dx, 0]: no measurement sees b);
  // Joseph form.
  MeasurementUpdate update(const Measurement& z);

  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_pose_; }
  const Eigen::Vector3d& bias() const { return b_; }
  const Matrix6& full_covariance() const { return P_; }
  const EkfParams& params() const { return params_; }

 private:
  void cache_pose_covariance();

  EkfParams params_;
  Eigen::Matrix<double, 6, 6> Q_;  // input noise covariance
  Eigen::Vector3d Qb_;             // bias random-walk intensities (per second)
  Eigen::Vector3d Pb0_;            // bias prior variances
  State x_;
  Eigen::Vector3d b_;
  Matrix6 P_;
  Covariance P_pose_;
};

}  // namespace obsloc
