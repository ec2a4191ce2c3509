// The Jacobians of the range models (eq. 2, and between two followers).
#include "obsloc/model/range_model.hpp"

namespace obsloc {

Eigen::RowVector3d range_jacobian(const State& x, double dh) {
  const double d = range_model(x, dh);
  if (!(d > 0.0)) return Eigen::RowVector3d::Zero();
  return Eigen::RowVector3d(x[0] / d, x[1] / d, 0.0);
}

FollowerRangeJacobian follower_range_jacobian(const State& x_k, const State& x_l, double dh) {
  FollowerRangeJacobian J;
  const double d = follower_range_model(x_k, x_l, dh);
  if (!(d > 0.0)) return J;
  J.wrt_k = Eigen::RowVector3d((x_k[0] - x_l[0]) / d, (x_k[1] - x_l[1]) / d, 0.0);
  J.wrt_l = -J.wrt_k;
  return J;
}

}  // namespace obsloc
