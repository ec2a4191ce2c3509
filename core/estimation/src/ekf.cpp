// EKF prediction (eq. 3) and measurement update (eq. 4).
#include "obsloc/estimation/ekf.hpp"

#include "obsloc/model/angles.hpp"
#include "obsloc/estimation/measurement_update.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

Eigen::Matrix<double, 6, 6> input_noise_covariance(const EkfParams& params) {
  const double qv = params.velocity_std * params.velocity_std;
  const double qr = params.yaw_rate_std * params.yaw_rate_std;
  return Eigen::Matrix<double, 6, 1>(qv, qv, qr, qv, qv, qr).asDiagonal();
}

RelativeEkf::RelativeEkf(const EkfParams& params)
    : params_(params), Q_(input_noise_covariance(params)) {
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

MeasurementUpdate RelativeEkf::update(const Measurement& z) {
  const Eigen::RowVector3d H = z.jacobian(x_);
  if (H.isZero()) return MeasurementUpdate{};  // e.g. a range at a co-located estimate: no direction
  MeasurementUpdate out = gated_innovation<3>(z, H, P_, z.predict(x_));
  if (out.gated) return out;
  const Eigen::Vector3d K = joseph_update<3>(H, out.innovation_variance, z.variance(), P_);
  x_ += K * out.innovation;
  x_[2] = wrap_angle(x_[2]);
  out.used = true;
  return out;
}

}  // namespace obsloc
