// The random-motion baseline of ref. [16] for M robots: each robot its own piecewise-constant
// random velocity, reversed every other period so the swarm stays together. With M = 2 it
// draws what RandomController draws, in the same order.
#pragma once

#include <cstdint>
#include <vector>

#include "obsloc/control/random_controller.hpp"
#include "obsloc/model/rng.hpp"
#include "obsloc/model/swarm.hpp"

namespace obsloc {

class SwarmRandomController {
 public:
  // dt: control step (s); draws come from the trial seed's controller stream.
  SwarmRandomController(const RandomParams& params, int robots, double dt, std::uint64_t trial_seed);

  // Every robot's body velocity for step `step`: at t = 0 and every odd period each robot
  // draws [v^x, v^y] uniform in [-v_max, v_max] (robot by robot); every even period it flies
  // the negative of its current one. Yaw rates zero.
  const std::vector<BodyVelocity>& command(std::int64_t step);

 private:
  RandomParams params_;
  std::int64_t steps_per_period_;
  Rng rng_;
  std::vector<BodyVelocity> current_;
  std::int64_t next_period_ = 0;
};

}  // namespace obsloc
