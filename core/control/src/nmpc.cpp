// The NMPC controller: each step the warm start, the problem's step data, one Ceres solve;
// the fallback when the solve fails; the diagnostics of the returned plan.
#include "obsloc/control/nmpc.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "nmpc_ceres.hpp"
#include "nmpc_costs.hpp"
#include "nmpc_problem.hpp"
#include "nmpc_warm_start.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/rotation.hpp"

namespace obsloc {

NmpcController::NmpcController(const NmpcParams& params, double control_dt)
    : params_(params),
      problem_(std::make_unique<NmpcProblem>(params)),
      warm_start_(std::make_unique<NmpcWarmStart>(params, control_dt)) {
  // read_config checks these choices; a hand-made NmpcParams is checked here.
  if (params_.warm_start_states != "shift" && params_.warm_start_states != "roll_out") {
    throw std::invalid_argument("NMPC: warm_start_states '" + params_.warm_start_states +
                                "' is not one of: shift, roll_out");
  }
  if (params_.line_search_interpolation != "quadratic" &&
      params_.line_search_interpolation != "cubic") {
    throw std::invalid_argument("NMPC: line_search_interpolation '" +
                                params_.line_search_interpolation + "' is not one of: cubic, quadratic");
  }
  cold_start(problem_->plan(), params_.v_max);
}

NmpcController::~NmpcController() = default;

const std::vector<Eigen::Vector3d>& NmpcController::planned_states() const {
  return problem_->plan().x;
}

const std::vector<Eigen::Vector4d>& NmpcController::planned_inputs() const {
  return problem_->plan().u;
}

void NmpcController::set_plan(const std::vector<Eigen::Vector3d>& x,
                              const std::vector<Eigen::Vector4d>& u, std::int64_t step) {
  NmpcPlan& plan = problem_->plan();
  warm_start_->made_at(step);
  std::copy(x.begin(), x.end(), plan.x.begin());
  std::copy(u.begin(), u.end(), plan.u.begin());
}

NmpcController::SolveReport NmpcController::solve_at(const ControllerInput& in, bool shift) {
  NmpcPlan& plan = problem_->plan();
  const Eigen::Vector3d planned_x0 = plan.x[0];  // the current plan's start, before set_step moves it
  if (problem_->set_step(in) || !solver_) solver_ = std::make_unique<NmpcCeresSolver>(*problem_);
  const bool states_moved = shift && warm_start_->move(plan, in.step, planned_x0);
  warm_start_->made_at(in.step);
  if (!states_moved) roll_out(plan, params_.dt);
  last_report_ = solver_->solve(params_);
  return last_report_;
}

// Fly the moved previous plan, clipped to 8e; the run goes on.
void NmpcController::fall_back() {
  ++failures_;
  NmpcPlan& plan = problem_->plan();
  const auto& moved = warm_start_->moved_inputs();
  for (std::size_t k = 0; k < plan.u.size(); ++k) {
    plan.u[k] = moved[k].allFinite() ? clip(moved[k], params_.v_min, params_.v_max)
                                     : Eigen::Vector4d::Zero();
  }
  if (plan.x[0].allFinite()) {
    roll_out(plan, params_.dt);
  } else {
    for (auto& x : plan.x) x.setZero();
  }
}

Input NmpcController::command(const ControllerInput& in, ControllerStatus& status) {
  const SolveReport report = solve_at(in, /*shift=*/in.step > 0);
  status.solve_ms = report.solve_ms;
  status.iterations = report.iterations;
  status.termination = report.termination;
  status.fallback = !report.ok;
  if (!report.ok) fall_back();
  status.solver_failures = failures_;
  status.cost = report.ok ? report.cost : plan_cost();  // Solve already evaluated it
  status.cost_observability = plan_observability_cost();
  fill_violations(status);
  const Eigen::Vector4d u0 = clip(problem_->plan().u[0], params_.v_min, params_.v_max);
  status.f_O = in.estimate.allFinite() ? f_O(in.estimate, u0) : 0.0;
  return to_input(u0);
}

double NmpcController::plan_cost() const {
  return solver_ && problem_->plan().is_finite() ? solver_->cost() : 0.0;
}

// J_O of the plan, through the residual the solver uses (nmpc_ceres.hpp).
double NmpcController::plan_observability_cost() const {
  return obsloc::plan_observability_cost(*problem_, params_);
}

// The largest violations in the returned plan: 8b's gaps, 8d's shortfall under d_safe, 8f's
// excursion from the box [p_min, p_max] (not the widened one).
void NmpcController::fill_violations(ControllerStatus& status) const {
  const auto& x = problem_->plan().x;
  const auto& u = problem_->plan().u;
  double dyn = 0.0, dsafe = 0.0, pos = 0.0;
  for (int k = 0; k < params_.horizon; ++k) {
    const Eigen::Vector4d& v = u[k];
    const Eigen::Vector2d v_rel = relative_velocity(Rotation2d(x[k][2]), v[0], v[1], v[2], v[3]);
    const Eigen::Vector3d f(v_rel[0], v_rel[1], 0.0);
    dyn = std::max(dyn, (x[k + 1] - x[k] - f * params_.dt).cwiseAbs().maxCoeff());
  }
  for (int k = 1; k <= params_.horizon; ++k) {
    const double d = x[k].head<2>().norm();
    dsafe = std::max(dsafe, params_.d_safe - d);
    for (int i = 0; i < 2; ++i) {
      pos = std::max({pos, x[k][i] - params_.p_max, params_.p_min - x[k][i]});
    }
  }
  status.max_violation_dynamics = dyn;
  status.max_violation_d_safe = std::max(0.0, dsafe);
  status.max_violation_position = std::max(0.0, pos);
}

}  // namespace obsloc
