// The swarm NMPC's residuals (swarm_nmpc.hpp): the pair NMPC's residuals (nmpc_costs.hpp)
// read through the swarm's blocks. Stage k has one input block u_k = [v_0, .., v_{M-1}] (2M)
// (2 per robot: v_0k, .., v_{M-1}k) and per follower f a position block p_fk; follower f's
// pair input is [v_0k, v_fk].
#pragma once

#include <memory>
#include <vector>

#include <ceres/cost_function.h>

#include "nmpc_costs.hpp"

namespace obsloc {

// A pair residual on the blocks (p_k, [v_i, v_j], p_{k+1}) of follower f's stage (the
// pair's StageCost: 8b, J_O, J_C, 8d to robot 0, 8f), read on the swarm's blocks
// (p_fk, v_0k, v_fk, p_f,k+1): the pair input gathered from robot 0's and follower f's
// velocity blocks, its Jacobian columns split between them.
class FollowerStageCost final : public ceres::CostFunction {
 public:
  // pair: parameter blocks {2, 4, 2}, at most kMaxRows residuals.
  explicit FollowerStageCost(std::unique_ptr<ceres::CostFunction> pair);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  static constexpr int kMaxRows = 16;
  std::unique_ptr<ceres::CostFunction> pair_;
};

// 8d between every two robots at one stage, each pair's radius its own: sqrt(w) max(0,
// d_0f - ||p_f||) for robot 0 and follower f, sqrt(w) max(0, d_fg - ||p_g - p_f||) for two
// followers f < g; the pair's SafeDistanceConstraint on p_f and on p_g - p_f. The radii are
// read at every evaluation from `radius` (rewritten every control step; it outlives this).
// Parameters: p_1k, .., p_{M-1}k (each 2); residuals and radii: 0-1, .., 0-(M-1), then the
// follower pairs 1-2, 1-3, .., 2-3, ...
class FollowerSafeDistances final : public ceres::CostFunction {
 public:
  FollowerSafeDistances(int followers, const std::vector<double>& radius, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  int followers_;
  const std::vector<double>& radius_;
  double weight_;
};

}  // namespace obsloc
