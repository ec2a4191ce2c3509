// The random-motion baseline of ref. [16]: piecewise-constant random velocities that
// reverse every other period so the pair stays together.
#pragma once

#include <cstdint>

#include "obsloc/config/defaults.hpp"
#include "obsloc/control/controller.hpp"
#include "obsloc/model/rng.hpp"

namespace obsloc {

// The `random:` section of default.yaml.
struct RandomParams {
  double v_max = defaults::random::v_max;    // m/s, each axis uniform in [-v_max, v_max]
  double period = defaults::random::period;  // s between changes
};

class RandomController : public Controller {
 public:
  // dt: control step (s); draws come from the trial seed's controller stream.
  RandomController(const RandomParams& params, double dt, std::uint64_t trial_seed);
  std::string name() const override { return "random"; }
  // At t = 0 and every odd period each robot draws a new velocity; every even period it
  // flies the negative of its current one. Yaw rates zero.
  Input command(const ControllerInput& in, ControllerStatus& status) override;

 private:
  RandomParams params_;
  std::int64_t steps_per_period_;
  Rng rng_;
  PlanarInput current_ = PlanarInput::Zero();
  std::int64_t next_period_ = 0;  // the next period boundary to apply
};

}  // namespace obsloc
