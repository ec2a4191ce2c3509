// Jacobians and discretization of the relative kinematics (eq. 1, 3).
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

Eigen::Matrix3d relative_dynamics_jacobian_state(const State& x, const Input& u) {
  const Eigen::Vector2d dw = Rotation2d(x[2]).rotate_derivative(u[kVjx], u[kVjy]);  // d(R v_j)/dpsi
  Eigen::Matrix3d a;
  a << 0.0, u[kRi], dw[0],
      -u[kRi], 0.0, dw[1],
      0.0, 0.0, 0.0;
  return a;
}

Eigen::Matrix<double, 3, 6> relative_dynamics_jacobian_input(const State& x, const Input& /*u*/) {
  const Eigen::Matrix2d R = Rotation2d(x[2]).matrix();
  Eigen::Matrix<double, 3, 6> b;
  //    vix   viy   ri     vjx      vjy      rj
  b << -1.0, 0.0, x[1], R(0, 0), R(0, 1), 0.0,
       0.0, -1.0, -x[0], R(1, 0), R(1, 1), 0.0,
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

}  // namespace obsloc
