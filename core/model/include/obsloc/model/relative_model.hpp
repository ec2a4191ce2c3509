// The relative kinematics of two robots (paper eq. 1, with yaw rates), their Jacobians, and
// the discrete prediction (eq. 3). Eq. 1 is written here once; the EKF, the NMPC residuals,
// the simulator's checks and the observability code all call it.
#pragma once

#include <type_traits>

#include <Eigen/Core>

#include "obsloc/model/jet_scalar.hpp"
#include "obsloc/model/rotation.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// Eq. 1, position part without yaw rates: v_rel = R(psi) v_j - v_i, robot j's velocity
// relative to robot i in i's frame (the whole of eq. 1 over the NMPC's horizon, r = 0).
template <typename T>
Eigen::Matrix<T, 2, 1> relative_velocity(const Rotation2<T>& R, const T& vix, const T& viy,
                                         const T& vjx, const T& vjy) {
  const Eigen::Matrix<T, 2, 1> w = R.rotate(vjx, vjy);
  return Eigen::Matrix<T, 2, 1>(w[0] - vix, w[1] - viy);
}

// Eq. 1: xdot = f(x, u) = [ v_rel + r_i [y, -x],  r_j - r_i ].
// Templated on the scalar so that Ceres jets can differentiate it (observability.hpp); the
// input has the state's scalar type where it is itself estimated (calibration_model.hpp).
template <typename T>
Eigen::Matrix<T, 3, 1> relative_dynamics(const Eigen::Matrix<T, 3, 1>& x,
                                         const Eigen::Matrix<T, 6, 1>& u) {
  const Eigen::Matrix<T, 2, 1> v =
      relative_velocity(Rotation2<T>(x[2]), u[kVix], u[kViy], u[kVjx], u[kVjy]);
  Eigen::Matrix<T, 3, 1> xdot;
  xdot[0] = v[0] + u[kRi] * x[1];
  xdot[1] = v[1] - u[kRi] * x[0];
  xdot[2] = u[kRj] - u[kRi];
  return xdot;
}

// Eq. 1 on jets with a measured (constant) input.
template <typename T, std::enable_if_t<!std::is_same_v<T, double>, int> = 0>
Eigen::Matrix<T, 3, 1> relative_dynamics(const Eigen::Matrix<T, 3, 1>& x, const Input& u) {
  Eigen::Matrix<T, 6, 1> ut;
  for (int i = 0; i < 6; ++i) ut[i] = constant<T>(u[i]);
  return relative_dynamics(x, ut);
}

// Continuous-time Jacobians of eq. 1: df/dx (3x3) and df/du (3x6).
Eigen::Matrix3d relative_dynamics_jacobian_state(const State& x, const Input& u);
Eigen::Matrix<double, 3, 6> relative_dynamics_jacobian_input(const State& x, const Input& u);

// Eq. 3, state part: F(x, u) = x + f(x, u) dt (yaw not wrapped here).
State predict_state(const State& x, const Input& u, double dt);
// Eq. 3 Jacobians: A = dF/dx = I + df/dx dt, B = dF/du = df/du dt.
Eigen::Matrix3d prediction_jacobian_state(const State& x, const Input& u, double dt);
Eigen::Matrix<double, 3, 6> prediction_jacobian_input(const State& x, const Input& u, double dt);

}  // namespace obsloc
