// Private to app: the swarm estimator's prediction over the interval between two samples, as
// the swarm replay and the live swarm estimator node make it. An interval of exactly one
// trial.dt step is predicted with dt itself (so that a recorded or live simulation gives the
// in-process trial's estimates bit for bit); any other in the fewest equal sub-steps of at
// most dt.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/records.hpp"

namespace obsloc {

// Returns the number of sub-steps predicted.
inline std::int64_t predict_swarm_interval(SwarmEstimator& estimator,
                                           const std::vector<BodyVelocity>& velocities,
                                           std::int64_t interval_us, double dt) {
  const std::int64_t step_us = step_utime(1, dt);
  if (interval_us == step_us) {
    estimator.predict(velocities, dt);
    return 1;
  }
  const auto parts = std::max<std::int64_t>(1, (interval_us + step_us - 1) / step_us);
  const double sub = static_cast<double>(interval_us) / 1e6 / static_cast<double>(parts);
  for (std::int64_t p = 0; p < parts; ++p) estimator.predict(velocities, sub);
  return parts;
}

}  // namespace obsloc
