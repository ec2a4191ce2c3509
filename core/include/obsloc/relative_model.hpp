// The relative kinematic model of two robots (paper eq. 1, with yaw rates) and the range
// model with heights (eq. 2), their Jacobians, and the discrete prediction (eq. 3).
#pragma once

#include <cmath>

#include <Eigen/Core>

#include "obsloc/types.hpp"

namespace obsloc {

// Eq. 1 with yaw rates kept: xdot = f(x, u) =
//   [ c(psi) vjx - s(psi) vjy - vix + ri*y,  s(psi) vjx + c(psi) vjy - viy - ri*x,  rj - ri ].
// Templated on the scalar so that Ceres jets can differentiate it (observability.hpp).
template <typename T, typename U>
Eigen::Matrix<T, 3, 1> relative_dynamics(const Eigen::Matrix<T, 3, 1>& x,
                                         const Eigen::Matrix<U, 6, 1>& u) {
  using std::cos;
  using std::sin;
  const T c = cos(x[2]);
  const T s = sin(x[2]);
  Eigen::Matrix<T, 3, 1> xdot;
  xdot[0] = c * u[kVjx] - s * u[kVjy] - u[kVix] + u[kRi] * x[1];
  xdot[1] = s * u[kVjx] + c * u[kVjy] - u[kViy] - u[kRi] * x[0];
  xdot[2] = T(u[kRj] - u[kRi]);
  return xdot;
}

// Continuous-time Jacobians of eq. 1: df/dx (3x3) and df/du (3x6).
Eigen::Matrix3d relative_dynamics_jacobian_state(const State& x, const Input& u);
Eigen::Matrix<double, 3, 6> relative_dynamics_jacobian_input(const State& x, const Input& u);

// Eq. 3, state part: F(x, u) = x + f(x, u) dt (yaw not wrapped here).
State predict_state(const State& x, const Input& u, double dt);
// Eq. 3 Jacobians: A = dF/dx = I + df/dx dt, B = dF/du = df/du dt.
Eigen::Matrix3d prediction_jacobian_state(const State& x, const Input& u, double dt);
Eigen::Matrix<double, 3, 6> prediction_jacobian_input(const State& x, const Input& u, double dt);

// Eq. 2: d = sqrt(x^2 + y^2 + dh^2), dh = h_j - h_i the height difference.
template <typename T>
T range_model(const Eigen::Matrix<T, 3, 1>& x, double dh) {
  using std::sqrt;
  return sqrt(x[0] * x[0] + x[1] * x[1] + T(dh * dh));
}

// H = dd/dx = [x/d, y/d, 0]; zero where d = 0 (the range says nothing there).
Eigen::RowVector3d range_jacobian(const State& x, double dh);

}  // namespace obsloc
