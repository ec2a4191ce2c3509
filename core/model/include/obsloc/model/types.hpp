// Small value types of the relative localization problem.
#pragma once

#include <Eigen/Core>

namespace obsloc {

// Relative state x = [x_ij, y_ij, psi_ij]: robot j's position (m) and relative yaw (rad)
// in robot i's horizontal frame.
using State = Eigen::Vector3d;

// Inputs of the relative model, u = [v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j]: each robot's
// horizontal-frame velocity (m/s) and yaw rate (rad/s).
using Input = Eigen::Matrix<double, 6, 1>;

// The NMPC's decision variables at one stage: the four planar velocities
// [v_i^x, v_i^y, v_j^x, v_j^y] of eq. 1 (yaw rates held at zero, as in the paper).
using PlanarInput = Eigen::Vector4d;

using Covariance = Eigen::Matrix3d;

// Indices into Input.
enum InputIndex { kVix = 0, kViy = 1, kRi = 2, kVjx = 3, kVjy = 4, kRj = 5 };

// The 6-input vector of a planar velocity command (yaw rates zero).
inline Input to_input(const PlanarInput& v) {
  Input u;
  u << v[0], v[1], 0.0, v[2], v[3], 0.0;
  return u;
}

inline PlanarInput to_planar(const Input& u) {
  return PlanarInput(u[kVix], u[kViy], u[kVjx], u[kVjy]);
}

}  // namespace obsloc
