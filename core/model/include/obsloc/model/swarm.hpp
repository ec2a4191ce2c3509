// The swarm's value types: M robots, robot 0 the paper's robot i (every relative state is
// in its frame), followers k = 1..M-1 each with its state x_0k = [x_0k, y_0k, psi_0k].
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "obsloc/model/types.hpp"

namespace obsloc {

// The most robots obsloc plans and estimates for.
inline constexpr int kMaxRobots = 8;

// One robot's measured or commanded motion in its horizontal frame: [v^x, v^y, r].
using BodyVelocity = Eigen::Vector3d;

// Two robots that range to each other, a < b.
struct RobotPair {
  int a = 0, b = 1;
  bool operator==(const RobotPair& o) const { return a == o.a && b == o.b; }
};

// The pairs that range: "all" (every pair, M(M-1)/2, in order 0-1, 0-2, .., 1-2, ..) or
// "star" (0-k only). With M = 2 both are the one pair 0-1. Throws std::invalid_argument on
// another name or M outside [2, kMaxRobots].
std::vector<RobotPair> ranging_pairs(int robots, const std::string& set);

// Eq. 1's input u for the pair 0-k: [v_0, r_0, v_k, r_k].
inline Input pair_input(const BodyVelocity& v0, const BodyVelocity& vk) {
  Input u;
  u << v0, vk;
  return u;
}

}  // namespace obsloc
