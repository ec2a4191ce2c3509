// Jacobians and discretization of the relative model (eq. 1-3).
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

Eigen::Matrix3d relative_dynamics_jacobian_state(const State& x, const Input& u) {
  const double c = std::cos(x[2]);
  const double s = std::sin(x[2]);
  Eigen::Matrix3d a;
  a << 0.0, u[kRi], -s * u[kVjx] - c * u[kVjy],
      -u[kRi], 0.0, c * u[kVjx] - s * u[kVjy],
      0.0, 0.0, 0.0;
  return a;
}

Eigen::Matrix<double, 3, 6> relative_dynamics_jacobian_input(const State& x, const Input& /*u*/) {
  const double c = std::cos(x[2]);
  const double s = std::sin(x[2]);
  Eigen::Matrix<double, 3, 6> b;
  //    vix   viy   ri     vjx  vjy  rj
  b << -1.0, 0.0, x[1], c, -s, 0.0,
       0.0, -1.0, -x[0], s, c, 0.0,
       0.0, 0.0, -1.0, 0.0, 0.0, 1.0;
  return b;
}

State predict_state(const State& x, const Input& u, double dt) {
  return x + relative_dynamics(x, u) * dt;
}

Eigen::Matrix3d prediction_jacobian_state(const State& x, const Input& u, double dt) {
  return Eigen::Matrix3d::Identity() + relative_dynamics_jacobian_state(x, u) * dt;
}

Eigen::Matrix<double, 3, 6> prediction_jacobian_input(const State& x, const Input& u, double dt) {
  return relative_dynamics_jacobian_input(x, u) * dt;
}

Eigen::RowVector3d range_jacobian(const State& x, double dh) {
  const double d = range_model(x, dh);
  if (!(d > 0.0)) return Eigen::RowVector3d::Zero();
  return Eigen::RowVector3d(x[0] / d, x[1] / d, 0.0);
}

}  // namespace obsloc
