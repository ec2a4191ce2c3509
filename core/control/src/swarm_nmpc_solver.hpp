// The swarm NMPC's least-squares problem and its solver: one problem over every follower's
// stages (their NmpcProblem's plan and data) and the swarm's inputs, built once per set of
// terms, solved by one of two back ends (nmpc.swarm_solver): "stagewise" (StageLeastSquares:
// Ceres' Levenberg-Marquardt on the block-tridiagonal normal equations of the stages) or
// "ceres" (a ceres::Problem, Solve as the pair's), the same steps up to rounding.
//
// Parameter blocks: per follower f, p_f0..p_fN (the first two entries of its x_k; p_f0
// constant: 8c); then per stage k each robot's velocity v_rk (2 entries of u_k, bounded:
// 8e). Stage k of the stagewise layout: v_0k..v_(M-1)k and p_1(k+1)..p_(M-1)(k+1).
// Residual blocks per stage k: per follower its pair stage (FollowerStageCost: 8b, J_O,
// J_C, 8d to robot 0, 8f), then J_O beyond the 0-f pairs' (nmpc.swarm_observability_pairs:
// all with the form sum: a FollowerPairObservabilityCost per follower pair; the form soft_min:
// one SwarmObservabilitySoftMin over the pairs, J_O then left out of the pair stages), then
// 8d with each pair's widened radius between every two robots at p_{., k+1}
// (FollowerSafeDistances), then J_U per robot (k >= 1).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nmpc_problem.hpp"
#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/control/nmpc_solve_report.hpp"

namespace ceres {
class Problem;
template <typename T>
class OrderedGroups;
}  // namespace ceres

namespace obsloc {

class StageLeastSquares;

// J_O (eq. 10) of the swarm's plan through the residuals the solver uses: the 0-f pairs'
// ObservabilityCost on each follower's pair view of the inputs (which must be up to date
// with u), and the follower pairs' FollowerPairObservabilityCost (form sum), or the stages'
// SwarmObservabilitySoftMin (form soft_min); the sum of their squares over the horizon.
double swarm_plan_observability_cost(const std::vector<std::unique_ptr<NmpcProblem>>& followers,
                                     const std::vector<Eigen::VectorXd>& u, const NmpcParams& params);

class SwarmNmpcSolver {
 public:
  // `followers` (one problem per follower, in order), `u` and `follower_radius` (8d's radius
  // of every pair of robots, FollowerSafeDistances) outlive the solver; back_end:
  // "stagewise" | "ceres".
  SwarmNmpcSolver(std::vector<std::unique_ptr<NmpcProblem>>& followers, std::vector<Eigen::VectorXd>& u,
                  const std::vector<double>& follower_radius, const std::string& back_end);
  ~SwarmNmpcSolver();
  SwarmNmpcSolver(const SwarmNmpcSolver&) = delete;
  SwarmNmpcSolver& operator=(const SwarmNmpcSolver&) = delete;

  // Solves from the plan as it stands; ok as the pair's, and every follower's plan finite.
  NmpcSolveReport solve(const NmpcParams& settings);
  // J at the plan: the sum of the squared residuals.
  double cost() const;

 private:
  std::vector<std::unique_ptr<NmpcProblem>>& followers_;
  std::vector<Eigen::VectorXd>& u_;
  std::unique_ptr<ceres::Problem> ceres_;  // one of the two
  std::shared_ptr<ceres::OrderedGroups<double*>> ordering_;
  std::unique_ptr<StageLeastSquares> stagewise_;
};

}  // namespace obsloc
