// The bias-augmented relative EKF: eq. 3-4 on [x, b].
#include "obsloc/estimation/bias_ekf.hpp"

#include "obsloc/model/angles.hpp"
#include "obsloc/estimation/measurement_update.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

namespace {

// [v, v, r]^2: the variances of a bias with velocity part v and yaw-rate part r.
Eigen::Vector3d squared(double v, double r) { return Eigen::Vector3d(v * v, v * v, r * r); }

}  // namespace

BiasAugmentedEkf::BiasAugmentedEkf(const EkfParams& params)
    : params_(params),
      Q_(input_noise_covariance(params)),
      Qb_(squared(params.bias_velocity_walk_std, params.bias_yaw_rate_walk_std)),
      Pb0_(squared(params.bias_velocity_std, params.bias_yaw_rate_std)) {
  reset(params.initial_state, params.P0_diag.asDiagonal());
}

void BiasAugmentedEkf::reset(const State& x, const Covariance& P) {
  x_ = x;
  x_[2] = wrap_angle(x_[2]);
  b_.setZero();
  P_.setZero();
  P_.topLeftCorner<3, 3>() = P;
  P_.bottomRightCorner<3, 3>() = Pb0_.asDiagonal();
  cache_pose_covariance();
}

void BiasAugmentedEkf::predict(const Input& u, double dt) {
  // A = [[I + df/dx dt, I dt], [0, I]], B = [df/du dt; 0].
  Matrix6 A = Matrix6::Identity();
  A.topLeftCorner<3, 3>() = prediction_jacobian_state(x_, u, dt);
  A.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * dt;
  const Eigen::Matrix<double, 3, 6> B = prediction_jacobian_input(x_, u, dt);
  x_ = predict_state(x_, u, dt) + b_ * dt;
  x_[2] = wrap_angle(x_[2]);
  P_ = (A * P_ * A.transpose()).eval();
  P_.topLeftCorner<3, 3>() += B * Q_ * B.transpose();
  P_.diagonal().tail<3>() += Qb_ * dt;
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: no aliasing
  cache_pose_covariance();
}

MeasurementUpdate BiasAugmentedEkf::update(const Measurement& z) {
  const Eigen::RowVector3d H3 = z.jacobian(x_);
  if (H3.isZero()) return MeasurementUpdate{};  // e.g. a range at a co-located estimate: no direction
  Eigen::Matrix<double, 1, 6> H = Eigen::Matrix<double, 1, 6>::Zero();
  H.head<3>() = H3;  // the measurement does not see b
  MeasurementUpdate out = gated_innovation<6>(z, H, P_, z.predict(x_));
  if (out.gated) return out;
  const Vector6 K = joseph_update<6>(H, out.innovation_variance, z.variance(), P_);
  x_ += K.head<3>() * out.innovation;
  x_[2] = wrap_angle(x_[2]);
  b_ += K.tail<3>() * out.innovation;
  cache_pose_covariance();
  out.used = true;
  return out;
}

void BiasAugmentedEkf::cache_pose_covariance() { P_pose_ = P_.topLeftCorner<3, 3>(); }

}  // namespace obsloc
