// Receding-horizon NMPC on Ceres: problem set-up once, warm start, solve, fallback.
#include "obsloc/control/nmpc.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include <ceres/ceres.h>

#include "nmpc_costs.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/rotation.hpp"
#include "obsloc/control/task.hpp"

namespace obsloc {
namespace {

Eigen::Vector4d clip(const Eigen::Vector4d& v, double lo, double hi) {
  return v.cwiseMax(lo).cwiseMin(hi);
}

}  // namespace

NmpcController::NmpcController(const NmpcParams& params, double control_dt)
    : params_(params), control_dt_(control_dt) {
  const auto n = static_cast<std::size_t>(params_.horizon);
  x_.assign(n + 1, Eigen::Vector3d::Zero());
  u_.assign(n, Eigen::Vector4d::Zero());
  shifted_.assign(n, Eigen::Vector4d::Zero());
  reference_.assign(n + 1, Eigen::Vector2d::Zero());
  p_lower_.assign(n + 1, Eigen::Vector2d::Constant(params_.p_min));
  p_upper_.assign(n + 1, Eigen::Vector2d::Constant(params_.p_max));
  initial_guess();
}

NmpcController::~NmpcController() = default;

// A non-degenerate first plan: u = 0 is a saddle of J_O (f_O and its gradient vanish), so
// the robots start on crossing velocities at half speed.
void NmpcController::initial_guess() {
  const double v = 0.5 * params_.v_max;
  for (std::size_t k = 0; k < u_.size(); ++k) u_[k] = Eigen::Vector4d(v, 0.0, 0.0, v);
}

void NmpcController::build_problem(bool with_task) {
  ceres::Problem::Options options;
  options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  options.enable_fast_removal = false;
  problem_ = std::make_unique<ceres::Problem>(options);
  const int n = params_.horizon;
  const NmpcParams& p = params_;

  // The position blocks are the first two entries of each x_k; psi (x_k[2]) is data.
  for (int k = 0; k <= n; ++k) problem_->AddParameterBlock(x_[k].data(), 2);
  problem_->SetParameterBlockConstant(x_[0].data());  // 8c
  for (int k = 0; k < n; ++k) {
    problem_->AddParameterBlock(u_[k].data(), 4);
    const double margin = p.input_bound_weight > 0.0 ? p.input_bound_margin : 0.0;
    for (int i = 0; i < 4; ++i) {  // 8e
      problem_->SetParameterLowerBound(u_[k].data(), i, p.v_min - margin);
      problem_->SetParameterUpperBound(u_[k].data(), i, p.v_max + margin);
    }
    if (p.input_bound_weight > 0.0) {
      problem_->AddResidualBlock(new InputBoundResidual(p.v_min, p.v_max, p.input_bound_weight),
                                 nullptr, u_[k].data());
    }
  }
  for (int k = 1; k <= n; ++k) {
    if (p.position_bound_weight > 0.0) continue;  // 8f as a penalty, in the stage costs
    for (int i = 0; i < 2; ++i) {  // 8f as Ceres bounds
      problem_->SetParameterLowerBound(x_[k].data(), i, p.p_min);
      problem_->SetParameterUpperBound(x_[k].data(), i, p.p_max);
    }
  }
  // 8d holds at the stage points; between two of them the relative position moves on a
  // chord of up to |v_rel|max dt, which dips inside the circle by at most its sagitta, so the
  // plan keeps that much more distance.
  const double half_chord = 0.5 * p.dt * 2.0 * std::sqrt(2.0) * std::max(std::abs(p.v_min), std::abs(p.v_max));
  const double d_plan = p.d_safe + (half_chord < p.d_safe
                                        ? p.d_safe - std::sqrt(p.d_safe * p.d_safe - half_chord * half_chord)
                                        : p.d_safe);
  using On = StageCost::On;
  for (int k = 0; k < n; ++k) {
    auto stage = std::make_unique<StageCost>(
        std::make_unique<DynamicsResidual>(p.dt, p.dynamics_weight, &psi_));                // 8b
    if (p.w_O > 0.0) {
      stage->add(std::make_unique<ObservabilityResidual>(p.a_O, p.eps_O, p.w_O, &psi_,
                                                         p.observability_distance_power),
                 On::kStateInput);                                                          // J_O
    }
    if (with_task) {
      stage->add(std::make_unique<TrackingResidual>(&reference_[k + 1], &sqrt_w_C_), On::kNextState);  // J_C
    }
    if (p.d_safe > 0.0 && p.d_safe_weight > 0.0) {
      stage->add(std::make_unique<SafeDistanceResidual>(d_plan, p.d_safe_weight), On::kNextState);  // 8d
    }
    if (p.position_bound_weight > 0.0) {
      stage->add(std::make_unique<PositionBoundResidual>(&p_lower_[k + 1], &p_upper_[k + 1],
                                                         p.position_bound_weight),
                 On::kNextState);                                                           // 8f
    }
    problem_->AddResidualBlock(stage.release(), nullptr, x_[k].data(), u_[k].data(), x_[k + 1].data());
    if (k > 0 && p.w_U > 0.0) {
      problem_->AddResidualBlock(new SmoothingResidual(p.w_U), nullptr, u_[k - 1].data(),
                                 u_[k].data());                                 // J_U
    }
  }
  // One elimination group of all blocks: what Ceres would otherwise build, block by block
  // in a std::map, at every Solve (a third of its preprocessing; same steps, bit for bit).
  // Only the free blocks: Ceres removes constant ones (x_0) from the ordering it is given.
  ordering_ = std::make_shared<ceres::ParameterBlockOrdering>();
  for (int k = 1; k <= n; ++k) ordering_->AddElementToGroup(x_[k].data(), 0);
  for (int k = 0; k < n; ++k) ordering_->AddElementToGroup(u_[k].data(), 0);
  task_active_ = with_task;
  built_ = true;
}

// The warm start is the previous plan moved by the whole stages (delta_t) that elapsed
// since it was made, its last input held; between two such moves (delta_t = 2 dt: every
// other step) the plan is re-solved as it stands. Its states are moved alike and
// translated to the new x_0 (or, with `roll_out`, integrated afresh). Measured against
// averaging the old plan over the moved grid (which blurs it a little at every step: 100
// times a second), against a grid fixed in absolute time with a shortened first stage, and
// (the states) against rolling them out and against moving them untranslated: README "NMPC".
int NmpcController::stages_elapsed(std::int64_t step) const {
  const double q = control_dt_ / params_.dt;  // stages per control step
  return static_cast<int>(std::floor(static_cast<double>(step) * q + 1e-9));
}

bool NmpcController::shift_plan(std::int64_t step, const Eigen::Vector3d& planned_x0) {
  const int n = params_.horizon;
  // Steps may be skipped (a live controller missing an estimate) or restart (a new run).
  const bool continues = last_step_ >= 0 && step > last_step_;
  const int m = std::clamp(continues ? stages_elapsed(step) - stages_elapsed(last_step_) : 0, 0, n);
  for (int k = 0; k < n; ++k) shifted_[k] = u_[std::min(n - 1, k + m)];  // the last one held
  for (int k = 0; k < n; ++k) u_[k] = clip(shifted_[k], params_.v_min, params_.v_max);
  if (!continues || !params_.warm_start_shift_states) return false;
  // The states move with the inputs and are translated to start at the new x_0 (8b does
  // not depend on the position, so every gap is kept and the first one is the old plan's
  // gap at that stage); the m new ones at the end follow the held input.
  const Eigen::Vector2d delta = x_[0].head<2>() - (m == 0 ? planned_x0 : x_[m]).head<2>();
  for (int k = 1; k + m <= n; ++k) x_[k] = x_[k + m];
  const double psi = x_[0][2];
  for (int k = 1; k <= n - m; ++k) {
    x_[k].head<2>() += delta;
    x_[k][2] = psi;
  }
  for (int k = std::max(1, n - m + 1); k <= n; ++k) x_[k] = next_state(x_[k - 1], u_[k - 1]);
  return true;
}

// x_{k+1} = x_k + f(x_k, u_k) dt (eq. 1 with zero yaw rates), clipped to 8f when 8f is a
// Ceres bound (Ceres needs a feasible start).
Eigen::Vector3d NmpcController::next_state(const Eigen::Vector3d& x, const Eigen::Vector4d& v) const {
  const Eigen::Vector2d f = relative_velocity(Rotation2d(x[2]), v[0], v[1], v[2], v[3]);
  Eigen::Vector3d next = x;
  next[0] += params_.dt * f[0];
  next[1] += params_.dt * f[1];
  if (params_.position_bound_weight <= 0.0) {
    next[0] = std::clamp(next[0], params_.p_min, params_.p_max);
    next[1] = std::clamp(next[1], params_.p_min, params_.p_max);
  }
  return next;
}

// States rolled out from x_0 with the current inputs (gaps closed).
void NmpcController::roll_out() {
  for (int k = 0; k < params_.horizon; ++k) x_[k + 1] = next_state(x_[k], u_[k]);
}

void NmpcController::prepare(const ControllerInput& in) {
  const bool with_task = in.task != nullptr && in.task->active();
  if (!built_ || with_task != task_active_) build_problem(with_task);
  // 8c: the initial state is the estimate saturated to [x_l, x_u].
  x_[0] = in.estimate.cwiseMax(params_.x_lower).cwiseMin(params_.x_upper);
  if (in.covariance.topLeftCorner<2, 2>().trace() < params_.saturate_above_trace_P) {
    x_[0].head<2>() = in.estimate.head<2>();  // converged: no blind spot outside the box
  }
  psi_ = Rotation2d(x_[0][2]);  // constant over the horizon (zero yaw rates)
  // 8f: a plan from an x_0 outside the box cannot be inside it at once; the penalty would
  // then close a dynamics gap (8b) rather than fly back, and the pair would keep drifting
  // away (measured: 72 m). So stage k's bounds are the box widened to x_0 minus what robot
  // i's own velocity alone can win back in k stages; inside the box they are the box.
  const double back = std::min(std::abs(params_.v_min), std::abs(params_.v_max)) * params_.dt;
  for (int k = 0; k <= params_.horizon; ++k) {
    const Eigen::Array2d win = Eigen::Array2d::Constant(back * k);
    p_upper_[k] = (x_[0].head<2>().array() - win).max(params_.p_max).matrix();
    p_lower_[k] = (x_[0].head<2>().array() + win).min(params_.p_min).matrix();
  }
  if (with_task) {
    double w = in.task->weight();
    if (params_.w_C_follows_trace_P) {
      // Remark 3: full weight once tr(P) <= 1 m^2, less while the estimate is uncertain.
      const double tr = in.covariance.trace();
      if (tr > 1.0) w /= tr;
    }
    sqrt_w_C_ = std::sqrt(w);
    for (int k = 0; k <= params_.horizon; ++k) reference_[k] = in.task->reference(in.t + k * params_.dt);
  }
}

NmpcController::SolveReport NmpcController::solve() {
  SolveReport report;
  if (!x_[0].allFinite()) {
    report.termination = "non-finite initial state";
    return report;
  }
  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  options.max_num_iterations = params_.max_iterations;
  if (params_.max_solve_ms > 0.0) options.max_solver_time_in_seconds = params_.max_solve_ms * 1e-3;
  options.initial_trust_region_radius = params_.initial_trust_region_radius;
  // Ceres runs a projected line search on any problem with parameter bounds (unless this is
  // 0); with cubic interpolation it evaluates all Jacobians at every trial point.
  options.max_num_line_search_step_size_iterations = params_.line_search_iterations;
  options.line_search_interpolation_type =
      params_.line_search_quadratic ? ceres::QUADRATIC : ceres::CUBIC;
  options.num_threads = 1;
  options.linear_solver_ordering = ordering_;
  options.logging_type = std::getenv("OBSLOC_CERES_PROGRESS") ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  options.minimizer_progress_to_stdout = std::getenv("OBSLOC_CERES_PROGRESS") != nullptr;
  ceres::Solver::Summary summary;
  const auto start = std::chrono::steady_clock::now();
  ceres::Solve(options, problem_.get(), &summary);
  report.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  report.iterations = static_cast<int>(summary.iterations.size()) - 1;
  report.preprocessor_ms = 1e3 * summary.preprocessor_time_in_seconds;
  report.residual_ms = 1e3 * summary.residual_evaluation_time_in_seconds;
  report.jacobian_ms = 1e3 * summary.jacobian_evaluation_time_in_seconds;
  report.linear_solver_ms = 1e3 * summary.linear_solver_time_in_seconds;
  report.termination = ceres::TerminationTypeToString(summary.termination_type);
  report.cost = 2.0 * summary.final_cost;
  report.ok = summary.termination_type != ceres::FAILURE &&
              summary.termination_type != ceres::USER_FAILURE && std::isfinite(report.cost) &&
              plan_is_finite();
  if (!report.ok && summary.termination_type != ceres::FAILURE &&
      summary.termination_type != ceres::USER_FAILURE) {
    report.termination = "non-finite plan";
  } else if (!report.ok) {
    report.termination += ": " + summary.message;
  }
  last_report_ = report;
  return report;
}

bool NmpcController::plan_is_finite() const {
  for (const auto& x : x_)
    if (!x.allFinite()) return false;
  for (const auto& u : u_)
    if (!u.allFinite()) return false;
  return true;
}

void NmpcController::set_plan(const std::vector<Eigen::Vector3d>& x,
                              const std::vector<Eigen::Vector4d>& u, std::int64_t step) {
  last_step_ = step;
  std::copy(x.begin(), x.end(), x_.begin());
  std::copy(u.begin(), u.end(), u_.begin());
}

NmpcController::SolveReport NmpcController::solve_at(const ControllerInput& in, bool shift) {
  const Eigen::Vector3d planned_x0 = x_[0];  // the current plan's start, before prepare() moves it
  prepare(in);
  const bool states_moved = shift && shift_plan(in.step, planned_x0);
  last_step_ = in.step;
  if (!states_moved) roll_out();
  return solve();
}

Input NmpcController::command(const ControllerInput& in, ControllerStatus& status) {
  const SolveReport report = solve_at(in, /*shift=*/in.step > 0);
  status.solve_ms = report.solve_ms;
  status.iterations = report.iterations;
  status.termination = report.termination;
  status.fallback = !report.ok;
  if (!report.ok) {
    // Fly the shifted previous plan, clipped to the bounds; the run goes on.
    ++failures_;
    for (std::size_t k = 0; k < u_.size(); ++k) {
      u_[k] = shifted_[k].allFinite() ? clip(shifted_[k], params_.v_min, params_.v_max)
                                      : Eigen::Vector4d::Zero();
    }
    if (x_[0].allFinite()) {
      roll_out();
    } else {
      for (auto& x : x_) x.setZero();
    }
  }
  status.solver_failures = failures_;
  status.cost = report.ok ? report.cost : plan_cost();  // Solve already evaluated it
  status.cost_observability = plan_observability_cost();
  fill_violations(status);
  const Eigen::Vector4d u0 = clip(u_[0], params_.v_min, params_.v_max);
  status.f_O = in.estimate.allFinite() ? f_O(in.estimate, u0) : 0.0;
  return to_input(u0);
}

double NmpcController::plan_cost() const {
  double cost = 0.0;
  if (problem_ && plan_is_finite()) {
    problem_->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  }
  return 2.0 * cost;
}

// J_O of the plan, through the residual the solver uses (one place for eq. 10's form).
double NmpcController::plan_observability_cost() const {
  const ObservabilityResidual j_o(params_.a_O, params_.eps_O, params_.w_O, &psi_,
                                  params_.observability_distance_power);
  double j = 0.0;
  for (int k = 0; k < params_.horizon; ++k) {
    const double* blocks[2] = {x_[k].data(), u_[k].data()};
    double r = 0.0;
    j_o.Evaluate(blocks, &r, nullptr);
    j += r * r;
  }
  return j;
}

void NmpcController::fill_violations(ControllerStatus& status) const {
  double dyn = 0.0, dsafe = 0.0, pos = 0.0;
  for (int k = 0; k < params_.horizon; ++k) {
    const Eigen::Vector3d& x = x_[k];
    const Eigen::Vector4d& v = u_[k];
    const Eigen::Vector2d v_rel = relative_velocity(Rotation2d(x[2]), v[0], v[1], v[2], v[3]);
    const Eigen::Vector3d f(v_rel[0], v_rel[1], 0.0);
    dyn = std::max(dyn, (x_[k + 1] - x - f * params_.dt).cwiseAbs().maxCoeff());
  }
  for (int k = 1; k <= params_.horizon; ++k) {
    const double d = x_[k].head<2>().norm();
    dsafe = std::max(dsafe, params_.d_safe - d);
    for (int i = 0; i < 2; ++i) {
      pos = std::max({pos, x_[k][i] - params_.p_max, params_.p_min - x_[k][i]});
    }
  }
  status.max_violation_dynamics = dyn;
  status.max_violation_d_safe = std::max(0.0, dsafe);
  status.max_violation_position = std::max(0.0, pos);
}

}  // namespace obsloc
