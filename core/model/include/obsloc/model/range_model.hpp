// The range between the two robots (paper eq. 2), with their height difference, and its
// Jacobian.
#pragma once

#include <Eigen/Core>

#include "obsloc/model/jet_scalar.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// Eq. 2: d = sqrt(x^2 + y^2 + dh^2), dh = h_j - h_i the height difference.
template <typename T>
T range_model(const Eigen::Matrix<T, 3, 1>& x, double dh) {
  return nested_sqrt(x[0] * x[0] + x[1] * x[1] + constant<T>(dh * dh));
}

// H = dd/dx = [x/d, y/d, 0]; zero where d = 0 (the range says nothing there).
Eigen::RowVector3d range_jacobian(const State& x, double dh);

// Eq. 2 between two followers k and l of robot 0 (the swarm), from their states in robot 0's
// frame: d = sqrt(|p_0l - p_0k|^2 + dh^2), dh = h_l - h_k.
template <typename T>
T follower_range_model(const Eigen::Matrix<T, 3, 1>& x_k, const Eigen::Matrix<T, 3, 1>& x_l,
                       double dh) {
  const T dx = x_l[0] - x_k[0], dy = x_l[1] - x_k[1];
  return nested_sqrt(dx * dx + dy * dy + constant<T>(dh * dh));
}

// dd/dx_k = [(x_k - x_l)/d, (y_k - y_l)/d, 0] and dd/dx_l = -dd/dx_k; zero where d = 0.
struct FollowerRangeJacobian {
  Eigen::RowVector3d wrt_k = Eigen::RowVector3d::Zero();
  Eigen::RowVector3d wrt_l = Eigen::RowVector3d::Zero();
};
FollowerRangeJacobian follower_range_jacobian(const State& x_k, const State& x_l, double dh);

}  // namespace obsloc
