// The swarm NMPC controller: per follower the pair's step data (8c, R(psi), 8f, J_C of its
// slot) and warm start on its pair view [v_0, v_f] of the swarm's inputs, one Ceres solve
// over all of them, the fallback and the diagnostics.
#include "obsloc/control/swarm_nmpc.hpp"

#include "obsloc/control/safety_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "nmpc_ceres.hpp"
#include "nmpc_costs.hpp"
#include "nmpc_problem.hpp"
#include "nmpc_warm_start.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/rotation.hpp"
#include "swarm_nmpc_solver.hpp"

namespace obsloc {

SwarmNmpcController::SwarmNmpcController(const NmpcParams& params, int robots, double control_dt)
    : params_(params), robots_(robots) {
  if (robots < 3 || robots > kMaxRobots) {
    throw std::invalid_argument("swarm NMPC: " + std::to_string(robots) +
                                " robots (3 to 8; 2 is the pair's NMPC)");
  }
  if (params_.warm_start_states != "shift" && params_.warm_start_states != "roll_out") {
    throw std::invalid_argument("NMPC: warm_start_states '" + params_.warm_start_states +
                                "' is not one of: shift, roll_out");
  }
  if (params_.swarm_solver != "stagewise" && params_.swarm_solver != "ceres") {
    throw std::invalid_argument("swarm NMPC: swarm_solver '" + params_.swarm_solver +
                                "' is not one of: stagewise, ceres");
  }
  if (params_.swarm_solver == "stagewise" && params_.line_search_interpolation != "quadratic" &&
      params_.line_search_iterations > 0) {
    throw std::invalid_argument("swarm NMPC: the stagewise solver's line search interpolates "
                                "quadratically only (line_search_interpolation '" +
                                params_.line_search_interpolation + "')");
  }
  if (params_.swarm_observability_pairs != "star" && params_.swarm_observability_pairs != "all") {
    throw std::invalid_argument("swarm NMPC: swarm_observability_pairs '" +
                                params_.swarm_observability_pairs + "' is not one of: star, all");
  }
  if (params_.swarm_observability_form != "sum" && params_.swarm_observability_form != "soft_min") {
    throw std::invalid_argument("swarm NMPC: swarm_observability_form '" +
                                params_.swarm_observability_form + "' is not one of: sum, soft_min");
  }
  if (!(params_.swarm_observability_p >= 1.0) || !std::isfinite(params_.swarm_observability_p)) {
    throw std::invalid_argument("swarm NMPC: swarm_observability_p must be finite and >= 1");
  }
  for (int f = 1; f < robots; ++f) {
    problems_.push_back(std::make_unique<NmpcProblem>(params_));
    warm_starts_.push_back(std::make_unique<NmpcWarmStart>(params_, control_dt));
  }
  // The pair's cold start for follower 1 (crossing velocities at half speed); each other
  // follower's velocity turned by its slot angle, so that no two followers start parallel.
  u_.assign(static_cast<std::size_t>(params_.horizon), Eigen::VectorXd::Zero(2 * robots));
  const double v = 0.5 * params_.v_max;
  for (auto& uk : u_) {
    uk[0] = v;
    for (int f = 1; f < robots; ++f) {
      const double a = formation_slot_angle(f, robots);
      uk[2 * f] = -std::sin(a) * v;
      uk[2 * f + 1] = std::cos(a) * v;
    }
  }
  to_pair_inputs();
  const auto followers = static_cast<std::size_t>(robots - 1);
  follower_radius_.assign(followers + followers * (followers - 1) / 2,
                          problems_.front()->planned_safe_distance());
}

SwarmNmpcController::~SwarmNmpcController() = default;

// 8d is planned from the estimates, whose errors the true distance carries: each pair's
// radius is widened by kMarginSigmas standard deviations of its planned relative position
// (0-f: the trace of follower f's position covariance; f-g: the sum of both, their
// cross-covariance left out), at most kMarginCap. Measured without it: 12 of 30 trials at
// M = 3 came closer than d_safe, mostly follower pairs (docs/swarm-nmpc.md).
void SwarmNmpcController::widen_safe_radii(const SwarmControllerInput& in) {
  constexpr double kMarginSigmas = 3.0, kMarginCap = 0.5;  // m
  const double planned = problems_.front()->planned_safe_distance();
  auto radius = [&](double var) {
    const double margin = std::isfinite(var) ? kMarginSigmas * std::sqrt(std::max(var, 0.0)) : kMarginCap;
    return planned + std::min(margin, kMarginCap);
  };
  auto var = [&](std::size_t f) { return in.covariances[f].topLeftCorner<2, 2>().trace(); };
  std::size_t row = 0;
  for (std::size_t f = 0; f < problems_.size(); ++f) follower_radius_[row++] = radius(var(f));
  for (std::size_t a = 0; a < problems_.size(); ++a) {
    for (std::size_t b = a + 1; b < problems_.size(); ++b) follower_radius_[row++] = radius(var(a) + var(b));
  }
}

const std::vector<Eigen::Vector3d>& SwarmNmpcController::planned_states(int follower) const {
  return problems_.at(static_cast<std::size_t>(follower - 1))->plan().x;
}

void SwarmNmpcController::to_pair_inputs() {
  for (std::size_t f = 0; f < problems_.size(); ++f) {
    auto& pair_u = problems_[f]->plan().u;
    const Eigen::Index col = 2 * static_cast<Eigen::Index>(f + 1);
    for (std::size_t k = 0; k < u_.size(); ++k) {
      pair_u[k] << u_[k][0], u_[k][1], u_[k][col], u_[k][col + 1];
    }
  }
}

void SwarmNmpcController::from_pair_inputs() {
  for (std::size_t f = 0; f < problems_.size(); ++f) {
    const auto& pair_u = problems_[f]->plan().u;
    const Eigen::Index col = 2 * static_cast<Eigen::Index>(f + 1);
    for (std::size_t k = 0; k < u_.size(); ++k) {
      if (f == 0) u_[k].head<2>() = pair_u[k].head<2>();
      u_[k].segment<2>(col) = pair_u[k].tail<2>();
    }
  }
}

NmpcSolveReport SwarmNmpcController::solve_at(const SwarmControllerInput& in, bool shift) {
  const std::size_t followers = problems_.size();
  if (in.estimates.size() != followers || in.covariances.size() != followers) {
    throw std::invalid_argument("swarm NMPC: one estimate and covariance per follower");
  }
  bool changed = false;
  std::vector<Eigen::Vector3d> planned_x0(followers);
  for (std::size_t f = 0; f < followers; ++f) {
    planned_x0[f] = problems_[f]->plan().x[0];
    std::unique_ptr<Task> slot;
    if (in.task != nullptr) {
      slot = std::make_unique<Task>(in.task->params(),
                                    formation_slot_angle(static_cast<int>(f) + 1, robots_));
    }
    ControllerInput pair_in;
    pair_in.step = in.step;
    pair_in.t = in.t;
    pair_in.estimate = in.estimates[f];
    pair_in.covariance = in.covariances[f];
    pair_in.task = slot.get();
    changed = problems_[f]->set_step(pair_in) || changed;
  }
  widen_safe_radii(in);
  if (changed || !solver_) {
    solver_ = std::make_unique<SwarmNmpcSolver>(problems_, u_, follower_radius_, params_.swarm_solver);
  }
  // Every follower's pair view moves alike (same stages elapsed, same clip), so v_0 agrees.
  to_pair_inputs();
  for (std::size_t f = 0; f < followers; ++f) {
    NmpcPlan& plan = problems_[f]->plan();
    const bool states_moved = shift && warm_starts_[f]->move(plan, in.step, planned_x0[f]);
    warm_starts_[f]->made_at(in.step);
    if (!states_moved) roll_out(plan, params_.dt);
  }
  from_pair_inputs();
  last_report_ = solver_->solve(params_);
  return last_report_;
}

// Fly the moved previous plan, clipped to 8e, each follower's states rolled out with it.
void SwarmNmpcController::fall_back() {
  ++failures_;
  for (std::size_t f = 0; f < problems_.size(); ++f) {
    NmpcPlan& plan = problems_[f]->plan();
    const auto& moved = warm_starts_[f]->moved_inputs();
    for (std::size_t k = 0; k < plan.u.size(); ++k) {
      plan.u[k] = moved[k].allFinite() ? clip(moved[k], params_.v_min, params_.v_max)
                                       : Eigen::Vector4d::Zero();
    }
  }
  from_pair_inputs();
  for (auto& problem : problems_) {
    NmpcPlan& plan = problem->plan();
    if (plan.x[0].allFinite()) {
      roll_out(plan, params_.dt);
    } else {
      for (auto& x : plan.x) x.setZero();
    }
  }
}

std::vector<BodyVelocity> SwarmNmpcController::command(const SwarmControllerInput& in,
                                                       ControllerStatus& status) {
  const NmpcSolveReport report = solve_at(in, /*shift=*/in.step > 0);
  status.solve_ms = report.solve_ms;
  status.iterations = report.iterations;
  status.termination = report.termination;
  status.fallback = !report.ok;
  if (!report.ok) fall_back();
  to_pair_inputs();
  status.solver_failures = failures_;
  status.cost = report.ok ? report.cost : (solver_ ? solver_->cost() : 0.0);
  status.cost_observability = plan_observability_cost();
  fill_violations(status);
  const Eigen::VectorXd u0 = safe_first_command(in);
  std::vector<BodyVelocity> commands(static_cast<std::size_t>(robots_), BodyVelocity::Zero());
  for (int r = 0; r < robots_; ++r) commands[static_cast<std::size_t>(r)] << u0[2 * r], u0[2 * r + 1], 0.0;
  double least = std::numeric_limits<double>::infinity();
  status.f_O = 0.0;
  auto consider = [&](double fo) {
    if (std::abs(fo) < least) {
      least = std::abs(fo);
      status.f_O = fo;
    }
  };
  for (std::size_t f = 0; f < problems_.size(); ++f) {
    const Eigen::Index col = 2 * static_cast<Eigen::Index>(f + 1);
    const PlanarInput v(u0[0], u0[1], u0[col], u0[col + 1]);
    consider(in.estimates[f].allFinite() ? f_O(in.estimates[f], v) : 0.0);
  }
  if (params_.swarm_observability_pairs == "all") {  // and f_O^{kl} of the follower pairs
    for (std::size_t a = 0; a < problems_.size(); ++a) {
      for (std::size_t b = a + 1; b < problems_.size(); ++b) {
        const Eigen::Index ca = 2 * static_cast<Eigen::Index>(a + 1), cb = 2 * static_cast<Eigen::Index>(b + 1);
        const PlanarInput v(u0[ca], u0[ca + 1], u0[cb], u0[cb + 1]);
        const bool finite = in.estimates[a].allFinite() && in.estimates[b].allFinite();
        consider(finite ? f_O_kl(in.estimates[a], in.estimates[b], v) : 0.0);
      }
    }
  }
  return commands;
}

// The plan's first stage clipped to 8e, and with nmpc.swarm_safety_rate > 0 through the
// barrier filter (safety_filter.hpp) on the estimates and each pair's widened radius.
Eigen::VectorXd SwarmNmpcController::safe_first_command(const SwarmControllerInput& in) const {
  const Eigen::VectorXd clipped = u_[0].cwiseMax(params_.v_min).cwiseMin(params_.v_max);
  if (params_.swarm_safety_rate <= 0.0) return clipped;
  const std::size_t followers = problems_.size();
  std::vector<double> yaw(followers + 1, 0.0);
  std::vector<SafetyPair> pairs;
  for (std::size_t f = 0; f < followers; ++f) {
    yaw[f + 1] = in.estimates[f][2];
    pairs.push_back({0, static_cast<int>(f) + 1, in.estimates[f].head<2>(), follower_radius_[f]});
  }
  std::size_t row = followers;
  for (std::size_t a = 0; a < followers; ++a) {
    for (std::size_t b = a + 1; b < followers; ++b) {
      pairs.push_back({static_cast<int>(a) + 1, static_cast<int>(b) + 1,
                       in.estimates[b].head<2>() - in.estimates[a].head<2>(), follower_radius_[row++]});
    }
  }
  return filter_swarm_commands(clipped, yaw, pairs, params_.swarm_safety_rate, params_.v_min, params_.v_max).u;
}

// J_O of the plan through the residuals the solver uses (swarm_nmpc_solver.hpp).
double SwarmNmpcController::plan_observability_cost() const {
  return swarm_plan_observability_cost(problems_, u_, params_);
}

// The largest violations over every follower: 8b's gaps, 8d's shortfall under d_safe (to
// robot 0 and between followers), 8f's excursion from the box [p_min, p_max].
void SwarmNmpcController::fill_violations(ControllerStatus& status) const {
  double dyn = 0.0, dsafe = 0.0, pos = 0.0;
  for (const auto& problem : problems_) {
    const auto& x = problem->plan().x;
    const auto& u = problem->plan().u;
    for (int k = 0; k < params_.horizon; ++k) {
      const Eigen::Vector4d& v = u[k];
      const Eigen::Vector2d v_rel = relative_velocity(Rotation2d(x[k][2]), v[0], v[1], v[2], v[3]);
      const Eigen::Vector3d f(v_rel[0], v_rel[1], 0.0);
      dyn = std::max(dyn, (x[k + 1] - x[k] - f * params_.dt).cwiseAbs().maxCoeff());
    }
    for (int k = 1; k <= params_.horizon; ++k) {
      dsafe = std::max(dsafe, params_.d_safe - x[k].head<2>().norm());
      for (int i = 0; i < 2; ++i) pos = std::max({pos, x[k][i] - params_.p_max, params_.p_min - x[k][i]});
    }
  }
  for (std::size_t a = 0; a < problems_.size(); ++a) {
    for (std::size_t b = a + 1; b < problems_.size(); ++b) {
      const auto& xa = problems_[a]->plan().x;
      const auto& xb = problems_[b]->plan().x;
      for (int k = 1; k <= params_.horizon; ++k) {
        dsafe = std::max(dsafe, params_.d_safe - (xb[k] - xa[k]).head<2>().norm());
      }
    }
  }
  status.max_violation_dynamics = dyn;
  status.max_violation_d_safe = std::max(0.0, dsafe);
  status.max_violation_position = std::max(0.0, pos);
}

}  // namespace obsloc

namespace obsloc {

// Copied into the storage the solver's blocks point at; each follower's warm start told the
// step, as a solve would.
void SwarmNmpcController::set_plan(const std::vector<std::vector<Eigen::Vector3d>>& x,
                                   const std::vector<Eigen::VectorXd>& u, std::int64_t step) {
  const std::size_t followers = problems_.size();
  const auto n = static_cast<std::size_t>(params_.horizon);
  if (x.size() != followers || u.size() != n) {
    throw std::invalid_argument("swarm NMPC: set_plan of " + std::to_string(x.size()) +
                                " followers and " + std::to_string(u.size()) + " stages; expected " +
                                std::to_string(followers) + " and " + std::to_string(n));
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (u[k].size() != 2 * robots_ || !u[k].allFinite()) {
      throw std::invalid_argument("swarm NMPC: set_plan: input " + std::to_string(k) +
                                  " is not " + std::to_string(2 * robots_) + " finite velocities");
    }
  }
  for (std::size_t f = 0; f < followers; ++f) {
    if (x[f].size() != n + 1) {
      throw std::invalid_argument("swarm NMPC: set_plan: follower " + std::to_string(f + 1) + " has " +
                                  std::to_string(x[f].size()) + " states; expected " + std::to_string(n + 1));
    }
    for (std::size_t k = 0; k <= n; ++k) {
      if (!x[f][k].allFinite()) {
        throw std::invalid_argument("swarm NMPC: set_plan: follower " + std::to_string(f + 1) +
                                    "'s state " + std::to_string(k) + " is not finite");
      }
    }
  }
  for (std::size_t f = 0; f < followers; ++f) {
    std::copy(x[f].begin(), x[f].end(), problems_[f]->plan().x.begin());
    warm_starts_[f]->made_at(step);
  }
  for (std::size_t k = 0; k < n; ++k) u_[k] = u[k];
  to_pair_inputs();
}

}  // namespace obsloc
