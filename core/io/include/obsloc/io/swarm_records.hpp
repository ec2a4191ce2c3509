// What the swarm's channels carry (sim.robots > 2; lcmtypes/README.md), as plain values.
// Odometry and ranges are the pair's records with robot ids (records.hpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/model/swarm.hpp"
#include "obsloc/model/types.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace obsloc {

// SWARM_ESTIMATE: robot 0's estimate of each follower.
struct FollowerEstimate {
  int robot = 1;
  State x = State::Zero();
  Covariance P = Covariance::Zero();
  int hypotheses = 1;
  bool joined = false;  // joint estimator: in the joint EKF
};
struct SwarmEstimateRecord {
  std::int64_t utime = 0;
  std::string estimator;
  std::vector<FollowerEstimate> followers;
};

// SWARM_GROUND_TRUTH: every robot's world pose and every follower's relative truth.
struct SwarmTruthRecord {
  std::int64_t utime = 0;
  std::vector<Pose> poses;       // robot 0..M-1
  std::vector<State> relative;   // follower 1..M-1 (index k - 1), psi wrapped
};

// SWARM_COMMAND: every robot's commanded body velocity [v^x, v^y, r].
struct SwarmCommandRecord {
  std::int64_t utime = 0;
  std::string controller;
  std::vector<BodyVelocity> velocity;
};

// --- Building ------------------------------------------------------------------------------
// `joined` is true for the followers a JointSwarmEstimator holds in its joint EKF.
SwarmEstimateRecord swarm_estimate_record(std::int64_t utime, const SwarmEstimator& estimator);
SwarmTruthRecord swarm_truth_record(std::int64_t utime, const SwarmSimulator& sim);

}  // namespace obsloc
