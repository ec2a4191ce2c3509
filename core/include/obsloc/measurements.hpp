// What the robots measure over one simulation step, as the estimator receives it.
#pragma once

#include "obsloc/types.hpp"

namespace obsloc {

struct Measurements {
  Input velocities;          // measured u = [vix, viy, ri, vjx, vjy, rj] (noisy)
  double height_i = 0.0;     // m
  double height_j = 0.0;     // m
  bool has_range = false;
  double range = 0.0;        // m (noisy)
};

}  // namespace obsloc
