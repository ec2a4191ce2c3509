// The Jacobian of the range model (eq. 2).
#include "obsloc/model/range_model.hpp"

namespace obsloc {

Eigen::RowVector3d range_jacobian(const State& x, double dh) {
  const double d = range_model(x, dh);
  if (!(d > 0.0)) return Eigen::RowVector3d::Zero();
  return Eigen::RowVector3d(x[0] / d, x[1] / d, 0.0);
}

}  // namespace obsloc
