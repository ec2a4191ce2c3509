// Random-motion baseline for the swarm.
#include "obsloc/control/swarm_random_controller.hpp"

#include <algorithm>
#include <cmath>

namespace obsloc {

SwarmRandomController::SwarmRandomController(const RandomParams& params, int robots, double dt,
                                             std::uint64_t trial_seed)
    : params_(params),
      steps_per_period_(std::max<std::int64_t>(1, std::llround(params.period / dt))),
      rng_(make_rng(trial_seed, RngStream::kController)),
      current_(static_cast<std::size_t>(robots), BodyVelocity::Zero()) {}

const std::vector<BodyVelocity>& SwarmRandomController::command(std::int64_t step) {
  const std::int64_t period = step / steps_per_period_;
  for (; next_period_ <= period; ++next_period_) {
    for (BodyVelocity& v : current_) {
      if (next_period_ % 2 == 0 && next_period_ > 0) {
        v = -v;
      } else {
        v[0] = rng_.uniform(-params_.v_max, params_.v_max);
        v[1] = rng_.uniform(-params_.v_max, params_.v_max);
      }
    }
  }
  return current_;
}

}  // namespace obsloc
