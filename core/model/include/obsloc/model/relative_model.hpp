// The relative kinematic model of two robots (paper eq. 1, with yaw rates) and the range
// model with heights (eq. 2), their Jacobians, and the discrete prediction (eq. 3).
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <ceres/jet.h>

#include "obsloc/model/types.hpp"

namespace obsloc {

// A constant of scalar type T: T itself for double, and for (nested) Ceres jets a jet with
// that value and zero derivatives. Ceres' jets take only their own scalar type, so
// constants must be lifted level by level when jets are nested (observability.hpp).
template <typename T>
struct ScalarConstant {
  static T make(double c) { return T(c); }
};
template <typename T, int N>
struct ScalarConstant<ceres::Jet<T, N>> {
  static ceres::Jet<T, N> make(double c) {
    ceres::Jet<T, N> j;  // default: zero derivatives
    j.a = ScalarConstant<T>::make(c);
    return j;
  }
};
template <typename T>
T constant(double c) {
  return ScalarConstant<T>::make(c);
}

// sqrt that also works on jets nested three deep (Ceres' own lifts double constants with
// T(1.0), which nested jets do not accept).
inline double nested_sqrt(double x) { return std::sqrt(x); }
template <typename T, int N>
ceres::Jet<T, N> nested_sqrt(const ceres::Jet<T, N>& f) {
  ceres::Jet<T, N> r;
  r.a = nested_sqrt(f.a);
  const T k = constant<T>(0.5) / r.a;  // d sqrt(a) = da / (2 sqrt(a))
  for (int i = 0; i < N; ++i) r.v[i] = f.v[i] * k;
  return r;
}

// Eq. 1 with yaw rates kept: xdot = f(x, u) =
//   [ c(psi) vjx - s(psi) vjy - vix + ri*y,  s(psi) vjx + c(psi) vjy - viy - ri*x,  rj - ri ].
// Templated on the scalar so that Ceres jets can differentiate it (observability.hpp).
template <typename T>
Eigen::Matrix<T, 3, 1> relative_dynamics(const Eigen::Matrix<T, 3, 1>& x, const Input& u) {
  using std::cos;
  using std::sin;
  const T c = cos(x[2]);
  const T s = sin(x[2]);
  auto k = [&](int i) { return constant<T>(static_cast<double>(u[i])); };
  Eigen::Matrix<T, 3, 1> xdot;
  xdot[0] = c * k(kVjx) - s * k(kVjy) - k(kVix) + k(kRi) * x[1];
  xdot[1] = s * k(kVjx) + c * k(kVjy) - k(kViy) - k(kRi) * x[0];
  xdot[2] = k(kRj) - k(kRi);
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
  return nested_sqrt(x[0] * x[0] + x[1] * x[1] + constant<T>(dh * dh));
}

// H = dd/dx = [x/d, y/d, 0]; zero where d = 0 (the range says nothing there).
Eigen::RowVector3d range_jacobian(const State& x, double dh);

}  // namespace obsloc
