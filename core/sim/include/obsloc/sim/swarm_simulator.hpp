// The swarm simulator: M robots' world-frame truth driven by commanded body velocities,
// each robot's noisy odometry and height, and the shared UWB ranges (range_schedule.hpp).
// Robot 0 is at sim.height_i, the followers at sim.height_j. Sensor faults (faults.hpp)
// are the pair simulator's only, not applied here yet.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "obsloc/model/rng.hpp"
#include "obsloc/model/swarm.hpp"
#include "obsloc/model/types.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {

// What the swarm measured over one step.
struct SwarmMeasurements {
  std::vector<BodyVelocity> velocities;  // per robot, measured (noisy)
  std::vector<double> heights;           // per robot, m
  std::optional<RobotPair> range_pair;   // the pair that ranged at the end of the step
  double range = 0.0;                    // m (noisy)
};

class SwarmSimulator {
 public:
  // Initial truth from the trial seed's truth stream: robot 0 first, then each follower,
  // drawn as the pair simulator draws robot j; for M >= 3 a follower closer than
  // `min_separation` (m, horizontally) to an earlier robot is drawn again. (M = 2 keeps the
  // pair simulator's draw as it is, so that its trials stay the same.)
  SwarmSimulator(const SimParams& params, int robots, const RangeSchedule& schedule,
                 double min_separation, std::uint64_t trial_seed);

  // Flies every robot one step at its commanded body velocity [v^x, v^y, r]; returns the
  // measurements. The noise is drawn every step in a fixed order (robot by robot, then the
  // range), whatever ranges, so that two controllers see the same noise sequences.
  SwarmMeasurements step(const std::vector<BodyVelocity>& commands);

  int robots() const { return static_cast<int>(poses_.size()); }
  const std::vector<Pose>& poses() const { return poses_; }
  // Follower k's true relative state in robot 0's frame [x_0k, y_0k, psi_0k wrapped].
  State relative_truth(int k) const;
  // The true range between two robots (eq. 2).
  double true_range(const RobotPair& pair) const;
  std::int64_t step_index() const { return step_; }
  const RangeSchedule& schedule() const { return schedule_; }

 private:
  SimParams params_;
  RangeSchedule schedule_;
  std::vector<Pose> poses_;
  Rng noise_;
  std::int64_t step_ = 0;
};

}  // namespace obsloc
