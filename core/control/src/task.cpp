// Formation and circle references (paper section 4.3), and a swarm's slots.
#include "obsloc/control/task.hpp"

#include <cmath>

namespace obsloc {

Eigen::Vector2d Task::reference(double t) const {
  const Eigen::Vector2d p = t < params_.circle_start
                                ? params_.formation
                                : Eigen::Vector2d(params_.circle_radius * Eigen::Vector2d(std::cos(t), std::sin(t)));
  if (slot_angle_ == 0.0) return p;
  const double c = std::cos(slot_angle_), s = std::sin(slot_angle_);
  return Eigen::Vector2d(c * p[0] - s * p[1], s * p[0] + c * p[1]);
}

double formation_slot_angle(int follower, int robots) {
  return 2.0 * M_PI * static_cast<double>(follower - 1) / static_cast<double>(robots - 1);
}

}  // namespace obsloc
