// Formation and circle references (paper section 4.3).
#include "obsloc/control/task.hpp"

#include <cmath>

namespace obsloc {

Eigen::Vector2d Task::reference(double t) const {
  if (t < params_.circle_start) return params_.formation;
  return params_.circle_radius * Eigen::Vector2d(std::cos(t), std::sin(t));
}

}  // namespace obsloc
