// The NMPC residuals' heading data (nmpc_costs.hpp).
#pragma once

#include <cmath>

namespace obsloc {

// The horizon's relative yaw psi with its cosine and sine, which the residuals read: set
// once per solve rather than computed in every evaluation.
struct Heading {
  double psi = 0.0, cos = 1.0, sin = 0.0;
  Heading() = default;
  explicit Heading(double yaw) { set(yaw); }
  void set(double yaw) {
    psi = yaw;
    cos = std::cos(yaw);
    sin = std::sin(yaw);
  }
};

}  // namespace obsloc
