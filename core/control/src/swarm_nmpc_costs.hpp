// The swarm NMPC's residuals (swarm_nmpc.hpp): the pair NMPC's residuals (nmpc_costs.hpp)
// read through the swarm's blocks, 8d between followers, and J_O over the follower pairs.
// Stage k has one input u_k = [v_0, .., v_{M-1}] (2M) in M blocks of 2 (v_0k, .., v_{M-1}k)
// and per follower f a position block p_fk; follower f's pair input is [v_0k, v_fk].
#pragma once

#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/sized_cost_function.h>

#include "nmpc_costs.hpp"
#include "nmpc_problem.hpp"
#include "obsloc/model/swarm.hpp"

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

// J_O (eq. 10) of the follower pair k-l: sqrt(w_O) a_O / (|f_O^{kl}| / d_kl^n + eps_O),
// f_O^{kl} of model/observability.hpp (eq. 6 for the pair's relative state, written through
// x_0k and x_0l), d_kl = ||p_0l - p_0k||, n = nmpc.observability_distance_power: the 0-f
// pairs' ObservabilityCost for two followers. psi_0k and psi_0l (their R) are read from the
// followers' step data. Parameters, all of one stage: the positions of x_0k and x_0l (the
// followers' position blocks), then v_k and v_l.
class FollowerPairObservabilityCost final : public ceres::SizedCostFunction<1, 2, 2, 2, 2> {
 public:
  FollowerPairObservabilityCost(const NmpcStepData& k, const NmpcStepData& l, double a_O,
                                double eps_O, double w_O, int distance_power);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const NmpcStepData& k_;
  const NmpcStepData& l_;
  double a_O_, eps_O_, sqrt_w_;
  int power_;
};

// J_O where the least observable pair dominates (nmpc.swarm_observability_form: soft_min):
// at stage k, with c_q = a_O / (|g_q| + eps_O) eq. 10's term of pair q (g = f_O / d^n of the
// 0-f pair, f_O^{kl} / d^n of the follower pair) and N = ||c||_2p = (sum_q c_q^2p)^(1/2p),
// one residual per pair r_q = sqrt(w_O) c_q (c_q / N)^(p - 1), so that sum_q r_q^2 =
// w_O N^2: the L_2p norm of the stage's terms, a soft maximum of them (a soft minimum of the
// observability), tending to w_O max_q c_q^2 (eq. 10 on the least observable pair alone) as
// p grows. p = 1: r_q = sqrt(w_O) c_q, the sum form's residuals themselves. One residual
// per pair keeps Gauss-Newton's J^T J of rank #pairs a stage (the one residual
// sqrt(w_O) N would give it rank 1). Parameters: p_1k, .., p_{M-1}k, then v_0k, ..,
// v_{M-1}k; `followers` (follower f's step data at f - 1) outlive it.
class SwarmObservabilitySoftMin final : public ceres::CostFunction {
 public:
  SwarmObservabilitySoftMin(std::vector<const NmpcStepData*> followers, std::vector<RobotPair> pairs,
                            double a_O, double eps_O, double w_O, int distance_power, double p);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  std::vector<const NmpcStepData*> followers_;
  std::vector<RobotPair> pairs_;
  double a_O_, eps_O_, sqrt_w_;
  int power_;
  double p_;
};

}  // namespace obsloc
