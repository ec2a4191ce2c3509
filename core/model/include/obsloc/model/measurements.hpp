// What the robots measure over one simulation step, as the estimator receives it, with the
// time stamps (simulation steps) of when each part was measured.
#pragma once

#include <cstdint>

#include "obsloc/model/types.hpp"

namespace obsloc {

struct Measurements {
  Input velocities;          // measured u = [vix, viy, ri, vjx, vjy, rj] (noisy)
  double height_i = 0.0;     // m
  double height_j = 0.0;     // m
  bool has_range = false;
  double range = 0.0;        // m (noisy)
  // Time stamps: the velocities are those over steps [velocities_step - 1, velocities_step],
  // the range was taken at range_step. Equal to the step they arrive at unless a delay fault
  // holds them back; velocities_step = 0: no velocities have arrived yet (the zeros above).
  std::int64_t velocities_step = 0;
  std::int64_t range_step = 0;
};

}  // namespace obsloc
