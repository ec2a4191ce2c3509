// A control-barrier-function safety filter on a swarm's velocity commands: the commands
// nearest the planner's (least squares) under which no pair's estimated distance falls
// faster than `rate` times its margin above the pair's safe radius, d/dt |p_ab| >=
// -rate (|p_ab| - r_ab) (a discrete-time-free first-order barrier on 8d), inside the 8e box.
// It guards 8d where the NMPC's single iteration does not: a plan that flies a pair straight
// through the safe disc is a stationary point of 8d's penalty (docs/swarm-nmpc.md).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace obsloc {

// One pair a < b of robots (0 = the estimating robot): b's position relative to a's in
// robot 0's frame, and the radius it must stay outside.
struct SafetyPair {
  int a = 0, b = 1;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  double radius = 0.0;
};

struct SafetyFilterResult {
  Eigen::VectorXd u;        // 2M body velocities [v_0, v_1, ...], filtered
  int active = 0;           // barrier rows the filter had to push on
  double max_residual = 0;  // largest barrier shortfall left (m/s; > 0: infeasible in the box)
};

// u: the 2M commanded body velocities; yaw[r]: robot r's yaw in robot 0's frame (yaw[0] =
// 0), turning its body velocity into robot 0's frame; pairs with a non-finite or zero p are
// skipped. Solved exactly by Hildreth's dual coordinate ascent on the barrier and box rows
// (at most `sweeps` passes). rate 0: u clipped to the box, nothing else.
SafetyFilterResult filter_swarm_commands(const Eigen::VectorXd& u, const std::vector<double>& yaw,
                                         const std::vector<SafetyPair>& pairs, double rate,
                                         double v_min, double v_max, int sweeps = 200);

}  // namespace obsloc
