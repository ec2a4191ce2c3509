// Seconds to whole steps of dt: the one conversion of configured durations and delays
// (faults.*_duration, faults.*_delay, estimator.fusion_lag), which read_config has checked
// are whole numbers of steps of trial.dt.
#pragma once

#include <cmath>

namespace obsloc {

inline int whole_steps(double seconds, double dt) {
  return static_cast<int>(std::round(seconds / dt));
}

}  // namespace obsloc
