// The calibrating relative EKF: eq. 3-4 on [x, k, g, b].
#include "obsloc/estimation/calibrating_ekf.hpp"

#include "obsloc/estimation/measurement_update.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

CalibratingEkf::CalibratingEkf(const EkfParams& params)
    : params_(params), Q_(input_noise_covariance(params)) {
  const double gw = params.gain_walk_std * params.gain_walk_std;
  const double bw = params.range_offset_walk_std * params.range_offset_walk_std;
  const double gk = params.speed_gain_std * params.speed_gain_std;
  const double gr = params.yaw_rate_gain_std * params.yaw_rate_gain_std;
  const double b = params.range_offset_std * params.range_offset_std;
  walk_ << 0.0, 0.0, 0.0, gw, gw, gw, gw, bw;
  prior_ << 0.0, 0.0, 0.0, gk, gk, gr, gr, b;
  reset(params.initial_state, params.P0_diag.asDiagonal());
}

void CalibratingEkf::reset(const State& x, const Covariance& P) {
  z_ << x[0], x[1], wrap_angle(x[2]), 1.0, 1.0, 1.0, 1.0, 0.0;
  P_ = prior_.asDiagonal();
  P_.topLeftCorner<3, 3>() = P;
  cache_pose();
}

void CalibratingEkf::reset(const Vector& z, const Matrix& P) {
  z_ = z;
  z_[2] = wrap_angle(z_[2]);
  P_ = P;
  cache_pose();
}

void CalibratingEkf::predict(const Input& u_measured, double dt) {
  const State x = z_.head<3>();
  const Input u = corrected_input(z_, u_measured);  // what the robots flew, by the gains
  // df/du at the corrected input; a gain's column is df/du times the measured inputs it scales.
  const Eigen::Matrix<double, 3, 6> Fu = relative_dynamics_jacobian_input(x, u);
  Matrix A = Matrix::Identity();
  A.topLeftCorner<3, 3>() = prediction_jacobian_state(x, u, dt);
  A.block<3, 1>(0, kSpeedGainI) = (Fu.col(kVix) * u_measured[kVix] + Fu.col(kViy) * u_measured[kViy]) * dt;
  A.block<3, 1>(0, kSpeedGainJ) = (Fu.col(kVjx) * u_measured[kVjx] + Fu.col(kVjy) * u_measured[kVjy]) * dt;
  A.block<3, 1>(0, kYawRateGainI) = Fu.col(kRi) * (u_measured[kRi] * dt);
  A.block<3, 1>(0, kYawRateGainJ) = Fu.col(kRj) * (u_measured[kRj] * dt);
  // The measured inputs' noise reaches the motion through the gains.
  Eigen::Matrix<double, 6, 1> gains;
  gains << z_[kSpeedGainI], z_[kSpeedGainI], z_[kYawRateGainI], z_[kSpeedGainJ], z_[kSpeedGainJ],
      z_[kYawRateGainJ];
  const Eigen::Matrix<double, 3, 6> B = Fu * gains.asDiagonal() * dt;

  z_.head<3>() = predict_state(x, u, dt);
  z_[2] = wrap_angle(z_[2]);
  P_ = (A * P_ * A.transpose()).eval();
  P_.topLeftCorner<3, 3>() += B * Q_ * B.transpose();
  P_.diagonal() += walk_ * dt;
  P_ = (0.5 * (P_ + P_.transpose())).eval();  // eval: no aliasing
  cache_pose();
}

MeasurementUpdate CalibratingEkf::update(const Measurement& z) {
  const Eigen::RowVector3d H3 = z.jacobian(x_);
  if (H3.isZero()) return MeasurementUpdate{};  // e.g. a range at a co-located estimate
  Eigen::Matrix<double, 1, kSize> H = Eigen::Matrix<double, 1, kSize>::Zero();
  H.head<3>() = H3;
  const bool range = z.circle().has_value();
  if (range) H[kRangeOffset] = 1.0;
  const double predicted = z.predict(x_) + (range ? z_[kRangeOffset] : 0.0);
  MeasurementUpdate out = gated_innovation<kSize>(z, H, P_, predicted);
  if (out.gated) return out;
  const Vector K = joseph_update<kSize>(H, out.innovation_variance, z.variance(), P_);
  z_ += K * out.innovation;
  z_[2] = wrap_angle(z_[2]);
  cache_pose();
  out.used = true;
  return out;
}

void CalibratingEkf::cache_pose() {
  x_ = z_.head<3>();
  P_pose_ = P_.topLeftCorner<3, 3>();
}

}  // namespace obsloc
