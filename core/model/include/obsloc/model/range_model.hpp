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

}  // namespace obsloc
