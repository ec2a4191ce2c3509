// EKF prediction (eq. 3) and range update (eq. 4).
#include "obsloc/estimation/ekf.hpp"

#include "obsloc/model/angles.hpp"
#include "obsloc/estimation/range_update.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

Eigen::Matrix<double, 6, 6> input_noise_covariance(const EkfParams& params) {
  const double qv = params.velocity_std * params.velocity_std;
  const double qr = params.yaw_rate_std * params.yaw_rate_std;
  return Eigen::Matrix<double, 6, 1>(qv, qv, qr, qv, qv, qr).asDiagonal();
}

RelativeEkf::RelativeEkf(const EkfParams& params)
    : params_(params), Q_(input_noise_covariance(params)), R_(params.range_std * params.range_std) {
  reset(params.initial_state, params.P0_diag.asDiagonal());
}

void RelativeEkf::reset(const State& x, const Covariance& P) {
  x_ = x;
  x_[2] = wrap_angle(x_[2]);
  P_ = P;
}

void RelativeEkf::predict(const Input& u, double dt) {
  const Eigen::Matrix3d A = prediction_jacobian_state(x_, u, dt);
  const Eigen::Matrix<double, 3, 6> B = prediction_jacobian_input(x_, u, dt);
  x_ = predict_state(x_, u, dt);
  x_[2] = wrap_angle(x_[2]);
  P_ = A * P_ * A.transpose() + B * Q_ * B.transpose();
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: no aliasing
}

RangeUpdate RelativeEkf::update_range(double range, double dh) {
  const Eigen::RowVector3d H = range_jacobian(x_, dh);
  if (H.isZero()) return RangeUpdate{};  // co-located estimate: the range carries no direction
  RangeUpdate out = range_innovation<3>(H, P_, range, range_model(x_, dh), R_, params_);
  if (out.gated) return out;
  const Eigen::Vector3d K = joseph_update<3>(H, out.innovation_variance, R_, P_);
  x_ += K * out.innovation;
  x_[2] = wrap_angle(x_[2]);
  out.used = true;
  return out;
}

}  // namespace obsloc
