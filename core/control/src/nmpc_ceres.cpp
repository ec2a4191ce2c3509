// The NMPC problem on Ceres: building the ceres::Problem, the solver options, Solve.
#include "nmpc_ceres.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include <ceres/ceres.h>

#include "nmpc_costs.hpp"

namespace obsloc {
namespace {

// The residual of one penalty term at stage k (J_U: between stages k - 1 and k).
std::unique_ptr<ceres::CostFunction> make_residual(const NmpcTerm& term, const NmpcProblem& problem,
                                                   int k) {
  const NmpcParams& p = problem.params();
  const NmpcStepData& data = problem.data();
  switch (term.kind) {
    case NmpcTermKind::kObservability:
      return std::make_unique<ObservabilityCost>(data, p.a_O, p.eps_O, p.w_O,
                                                 p.observability_distance_power);
    case NmpcTermKind::kCoordination:
      return std::make_unique<CoordinationCost>(data, k + 1);
    case NmpcTermKind::kSafeDistance:
      return std::make_unique<SafeDistanceConstraint>(problem.planned_safe_distance(),
                                                      p.d_safe_weight);
    case NmpcTermKind::kPositionBounds:
      return std::make_unique<PositionBoundConstraint>(data, k + 1, p.position_bound_weight);
    case NmpcTermKind::kSmoothing:
      return std::make_unique<SmoothingCost>(p.w_U);
    default:
      throw std::logic_error(std::string("NMPC: no residual for ") + term.label);
  }
}

}  // namespace

std::unique_ptr<ceres::Problem> make_nmpc_ceres_problem() {
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  options.enable_fast_removal = false;
  return std::make_unique<ceres::Problem>(options);
}

std::unique_ptr<StageCost> make_stage_cost(const NmpcProblem& problem, int k, bool observability) {
  const NmpcParams& p = problem.params();
  auto stage = std::make_unique<StageCost>(
      std::make_unique<DynamicsConstraint>(problem.data(), p.dt, p.dynamics_weight));  // 8b
  for (const NmpcTerm& term : problem.terms()) {
    if (!observability && term.kind == NmpcTermKind::kObservability) continue;
    if (term.reads == NmpcReads::kStateInput || term.reads == NmpcReads::kNextState) {
      stage->add(make_residual(term, problem, k), term.reads);
    }
  }
  return stage;
}

NmpcCeresSolver::NmpcCeresSolver(NmpcProblem& problem)
    : problem_(problem), ceres_(make_nmpc_ceres_problem()) {
  const int n = problem.horizon();
  const NmpcParams& p = problem.params();
  NmpcPlan& plan = problem.plan();
  const auto& terms = problem.terms();
  if (terms.empty() || terms.front().kind != NmpcTermKind::kDynamics) {
    throw std::logic_error("NMPC: 8b must be the first term");
  }

  // The position blocks are the first two entries of each x_k; psi (x_k[2]) is data.
  for (int k = 0; k <= n; ++k) ceres_->AddParameterBlock(plan.x[k].data(), 2);
  for (int k = 0; k < n; ++k) ceres_->AddParameterBlock(plan.u[k].data(), 4);
  for (const NmpcTerm& term : terms) {
    if (term.kind == NmpcTermKind::kInitialState) {  // 8c
      ceres_->SetParameterBlockConstant(plan.x[0].data());
    } else if (term.kind == NmpcTermKind::kInputBounds) {  // 8e
      for (int k = 0; k < n; ++k) {
        for (int i = 0; i < 4; ++i) {
          ceres_->SetParameterLowerBound(plan.u[k].data(), i, p.v_min);
          ceres_->SetParameterUpperBound(plan.u[k].data(), i, p.v_max);
        }
      }
    }
  }
  for (int k = 0; k < n; ++k) {
    ceres_->AddResidualBlock(make_stage_cost(problem, k).release(), nullptr, plan.x[k].data(),
                             plan.u[k].data(), plan.x[k + 1].data());
    for (const NmpcTerm& term : terms) {
      if (term.reads == NmpcReads::kInputPair && k > 0) {
        ceres_->AddResidualBlock(make_residual(term, problem, k).release(), nullptr,
                                 plan.u[k - 1].data(), plan.u[k].data());
      }
    }
  }
  // One elimination group of all blocks: what Ceres would otherwise build, block by block
  // in a std::map, at every Solve (a third of its preprocessing; same steps, bit for bit).
  // Only the free blocks: Ceres removes constant ones (x_0) from the ordering it is given.
  ordering_ = std::make_shared<ceres::ParameterBlockOrdering>();
  for (int k = 1; k <= n; ++k) ordering_->AddElementToGroup(plan.x[k].data(), 0);
  for (int k = 0; k < n; ++k) ordering_->AddElementToGroup(plan.u[k].data(), 0);
}

NmpcCeresSolver::~NmpcCeresSolver() = default;

NmpcSolveReport NmpcCeresSolver::solve(const NmpcParams& settings) {
  if (!problem_.plan().x[0].allFinite()) {
    NmpcSolveReport report;
    report.termination = "non-finite initial state";
    return report;
  }
  NmpcSolveReport report = solve_nmpc_problem(*ceres_, ordering_, settings);
  if (report.ok && !problem_.plan().is_finite()) {
    report.ok = false;
    report.termination = "non-finite plan";
  }
  return report;
}

double plan_observability_cost(const NmpcProblem& problem, const NmpcParams& params) {
  const ObservabilityCost j_o(problem.data(), params.a_O, params.eps_O, params.w_O,
                              params.observability_distance_power);
  const NmpcPlan& plan = problem.plan();
  double j = 0.0;
  for (int k = 0; k < params.horizon; ++k) {
    const double* blocks[2] = {plan.x[k].data(), plan.u[k].data()};
    double r = 0.0;
    j_o.Evaluate(blocks, &r, nullptr);
    j += r * r;
  }
  return j;
}

NmpcSolveReport solve_nmpc_problem(ceres::Problem& problem,
                                   const std::shared_ptr<ceres::OrderedGroups<double*>>& ordering,
                                   const NmpcParams& settings) {
  NmpcSolveReport report;
  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  options.max_num_iterations = settings.max_iterations;
  if (settings.max_solve_ms > 0.0) options.max_solver_time_in_seconds = settings.max_solve_ms * 1e-3;
  options.initial_trust_region_radius = settings.initial_trust_region_radius;
  // Ceres runs a projected line search on any problem with parameter bounds (8e; unless
  // this is 0); with cubic interpolation it evaluates all Jacobians at every trial point.
  options.max_num_line_search_step_size_iterations = settings.line_search_iterations;
  options.line_search_interpolation_type =
      settings.line_search_interpolation == "quadratic" ? ceres::QUADRATIC : ceres::CUBIC;
  options.num_threads = 1;
  options.linear_solver_ordering = ordering;
  const bool progress = std::getenv("OBSLOC_CERES_PROGRESS") != nullptr;
  options.logging_type = progress ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  options.minimizer_progress_to_stdout = progress;
  ceres::Solver::Summary summary;
  const auto start = std::chrono::steady_clock::now();
  ceres::Solve(options, &problem, &summary);
  report.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  report.iterations = static_cast<int>(summary.iterations.size()) - 1;
  report.preprocessor_ms = 1e3 * summary.preprocessor_time_in_seconds;
  report.residual_ms = 1e3 * summary.residual_evaluation_time_in_seconds;
  report.jacobian_ms = 1e3 * summary.jacobian_evaluation_time_in_seconds;
  report.linear_solver_ms = 1e3 * summary.linear_solver_time_in_seconds;
  report.termination = ceres::TerminationTypeToString(summary.termination_type);
  // J at the returned plan: the cost of the last accepted iterate (iteration 0 is). Ceres'
  // final_cost is the last iteration's, a rejected candidate's when the last step failed.
  double final_cost = summary.initial_cost;
  for (const ceres::IterationSummary& it : summary.iterations) {
    if (it.step_is_successful) final_cost = it.cost;
  }
  report.cost = 2.0 * final_cost;
  const bool usable = summary.IsSolutionUsable();
  report.ok = usable && std::isfinite(report.cost);
  if (!usable) {
    report.termination += ": " + summary.message;
  } else if (!report.ok) {
    report.termination = "non-finite plan";
  }
  return report;
}

double NmpcCeresSolver::cost() const {
  double cost = 0.0;
  ceres_->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  return 2.0 * cost;
}

}  // namespace obsloc
