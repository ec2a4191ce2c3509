// Random-motion baseline.
#include "obsloc/control/random_controller.hpp"

#include <algorithm>
#include <cmath>

#include "obsloc/model/observability.hpp"

namespace obsloc {

RandomController::RandomController(const RandomParams& params, double dt,
                                   std::uint64_t trial_seed)
    : params_(params),
      steps_per_period_(std::max<std::int64_t>(1, std::llround(params.period / dt))),
      rng_(make_rng(trial_seed, RngStream::kController)) {}

Input RandomController::command(const ControllerInput& in, ControllerStatus& status) {
  // Every period boundary up to this step is applied in order, so a caller that skips
  // steps (a live node that missed an estimate) still flies the same sequence.
  const std::int64_t period = in.step / steps_per_period_;
  for (; next_period_ <= period; ++next_period_) {
    if (next_period_ % 2 == 0 && next_period_ > 0) {
      current_ = -current_;  // even seconds: fly back
    } else {
      for (int k = 0; k < 4; ++k) current_[k] = rng_.uniform(-params_.v_max, params_.v_max);
    }
  }
  status.f_O = f_O(in.estimate, current_);
  return to_input(current_);
}

}  // namespace obsloc
