// The NMPC's Ceres back end: a ceres::Problem built from the problem description
// (nmpc_problem.hpp) on its plan and data, the solver options, Solve, and its report.
//
// Built once per set of terms: a control step rewrites the plan's values and the step data
// in place and solves again. Parameter blocks: p_0..p_N (the first two entries of each x_k;
// p_0 held constant: 8c), then u_0..u_{N-1} (bounded: 8e). Residual blocks, per stage k: one
// StageCost (8b, J_O, J_C, 8d, 8f), then J_U (k >= 1).
#pragma once

#include <memory>

#include "nmpc_problem.hpp"
#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/control/nmpc_solve_report.hpp"

namespace ceres {
class Problem;
template <typename T>
class OrderedGroups;
}  // namespace ceres

namespace obsloc {

class StageCost;

// Stage k's residual block: 8b, then the problem's terms that read p_k and u_k or p_{k+1}
// (J_O, J_C, 8d, 8f), in the order of problem.terms(); it reads problem.data(). Without
// `observability`, J_O is left out (the swarm's soft minimum takes it over).
std::unique_ptr<StageCost> make_stage_cost(const NmpcProblem& problem, int k,
                                           bool observability = true);

// J_O (eq. 10) of the problem's plan, through the residual the solver uses (one place for
// its form): the sum over the horizon of the squared ObservabilityCost.
double plan_observability_cost(const NmpcProblem& problem, const NmpcParams& params);

// An empty ceres::Problem as every NMPC builds it: it owns its cost functions, blocks are
// never removed.
std::unique_ptr<ceres::Problem> make_nmpc_ceres_problem();

// One Solve of a built NMPC problem with the solver settings of `settings` (the options
// every NMPC uses: LM, sparse normal Cholesky, one thread, the line search); ok: Ceres'
// Summary::IsSolutionUsable() and a finite cost (the caller checks its plan is finite).
NmpcSolveReport solve_nmpc_problem(ceres::Problem& problem,
                                   const std::shared_ptr<ceres::OrderedGroups<double*>>& ordering,
                                   const NmpcParams& settings);

class NmpcCeresSolver {
 public:
  // `problem` outlives the solver; its terms are those at construction.
  explicit NmpcCeresSolver(NmpcProblem& problem);
  ~NmpcCeresSolver();
  NmpcCeresSolver(const NmpcCeresSolver&) = delete;
  NmpcCeresSolver& operator=(const NmpcCeresSolver&) = delete;

  // Solves from the plan as it stands, with the solver settings of `settings` (iterations,
  // time cap, trust region, line search); the plan is left at Ceres' result. ok: Ceres'
  // Summary::IsSolutionUsable(), a finite cost and a finite plan.
  NmpcSolveReport solve(const NmpcParams& settings);

  // J at the plan for the current step data: the sum of the squared residuals.
  double cost() const;

 private:
  NmpcProblem& problem_;
  std::unique_ptr<ceres::Problem> ceres_;
  std::shared_ptr<ceres::OrderedGroups<double*>> ordering_;  // Ceres' linear_solver_ordering
};

}  // namespace obsloc
