// The one driver of a swarm's controller (sim.robots M > 2): the in-process swarm trial, the
// live swarm controller node and replay's what-if on a swarm recording all build it by name
// from the configuration (the random baseline of ref. [16] or the swarm NMPC, swarm_nmpc.hpp)
// and give it the same inputs: every follower's estimate and covariance as SWARM_ESTIMATE
// carries them, the control step and time, and the configured task (docs/swarm-nmpc.md).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "obsloc/control/controller.hpp"
#include "obsloc/control/swarm_nmpc.hpp"
#include "obsloc/control/swarm_random_controller.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/swarm_records.hpp"

namespace obsloc {

class SwarmControllerRunner {
 public:
  // controller: "random" or "nmpc"; robots: M in [3, kMaxRobots]; seed: the trial seed (the
  // random baseline's draws). Throws std::invalid_argument for another name, and for what the
  // NMPC's constructor refuses.
  SwarmControllerRunner(const std::string& controller, const Config& config, int robots,
                        std::uint64_t seed);
  ~SwarmControllerRunner();
  SwarmControllerRunner(const SwarmControllerRunner&) = delete;
  SwarmControllerRunner& operator=(const SwarmControllerRunner&) = delete;

  const std::string& name() const { return name_; }
  // The NMPC reports every step (CONTROLLER_STATUS); the random baseline does not.
  bool reports_status() const { return nmpc_ != nullptr; }

  // Every robot's body velocity for control step `step` at time t (s), from the estimate e
  // (followers 1..M-1 in order; std::invalid_argument otherwise). The random baseline flies
  // its schedule at `step` (catching up over steps it did not see); the NMPC plans from e and
  // fills status().
  const std::vector<BodyVelocity>& command(const SwarmEstimateRecord& e, std::int64_t step, double t);
  const ControllerStatus& status() const { return status_; }
  // The NMPC (null for the random baseline): its plan, for tests and benchmarks.
  const SwarmNmpcController* nmpc() const { return nmpc_.get(); }

 private:
  std::string name_;
  int robots_;
  Task task_;
  std::unique_ptr<SwarmRandomController> random_;
  std::unique_ptr<SwarmNmpcController> nmpc_;
  SwarmControllerInput in_;
  ControllerStatus status_;
  std::vector<BodyVelocity> u_;
};

}  // namespace obsloc
