// The swarm controller at one estimate.
#include "obsloc/app/swarm_controller_runner.hpp"

#include <stdexcept>

#include <fmt/format.h>

namespace obsloc {

SwarmControllerRunner::SwarmControllerRunner(const std::string& controller, const Config& config,
                                             int robots, std::uint64_t seed)
    : name_(controller), robots_(robots), task_(config.task) {
  if (controller == "random") {
    random_ = std::make_unique<SwarmRandomController>(config.random, robots, config.trial.dt, seed);
  } else if (controller == "nmpc") {
    nmpc_ = std::make_unique<SwarmNmpcController>(config.nmpc, robots, config.trial.dt);
  } else {
    throw std::invalid_argument(fmt::format("sim.robots = {}: controller '{}' does not plan a "
                                            "swarm; use random or nmpc", robots, controller));
  }
}

SwarmControllerRunner::~SwarmControllerRunner() = default;

const std::vector<BodyVelocity>& SwarmControllerRunner::command(const SwarmEstimateRecord& e,
                                                                std::int64_t step, double t) {
  if (random_) {
    u_ = random_->command(step);
    return u_;
  }
  if (static_cast<int>(e.followers.size()) != robots_ - 1) {
    throw std::invalid_argument(fmt::format("swarm controller: an estimate of {} followers for a "
                                            "swarm of {} robots", e.followers.size(), robots_));
  }
  in_.step = step;
  in_.t = t;
  in_.task = task_.active() ? &task_ : nullptr;
  in_.estimates.clear();
  in_.covariances.clear();
  for (std::size_t f = 0; f < e.followers.size(); ++f) {
    if (e.followers[f].robot != static_cast<int>(f) + 1) {
      throw std::invalid_argument(fmt::format("swarm controller: the estimate's follower {} is "
                                              "robot {}", f + 1, e.followers[f].robot));
    }
    in_.estimates.push_back(e.followers[f].x);
    in_.covariances.push_back(e.followers[f].P);
  }
  u_ = nmpc_->command(in_, status_);
  return u_;
}

}  // namespace obsloc
