// Parameters of the observability-maximizing NMPC (paper section 3 and 4.1).
#pragma once

#include <string>

#include <Eigen/Core>

#include "obsloc/config/defaults.hpp"

namespace obsloc {

// The `nmpc:` section of default.yaml.
struct NmpcParams {
  int horizon = defaults::nmpc::horizon;  // N stages
  double dt = defaults::nmpc::dt;  // delta_t, s (T_f = N delta_t = 1 s)
  // J_O (eq. 10): w_O * (a_O / (|f_O| + eps_O))^2 per stage.
  double a_O = defaults::nmpc::a_O;
  double eps_O = defaults::nmpc::eps_O;
  double w_O = defaults::nmpc::w_O;
  // J_O on f_O / d^k; 0 = eq. 10 as printed (nmpc_costs.hpp)
  int observability_distance_power = defaults::nmpc::observability_distance_power;
  // The swarm NMPC's J_O (M > 2; the pair's NMPC ignores these; docs/swarm-nmpc.md): over
  // the pairs "star" (0-f, each on its f_O) or "all" (also every follower pair k-l, on its
  // f_O^{kl}); "sum": eq. 10 per pair, summed; "soft_min": per stage the L_2p norm of the
  // pairs' eq. 10 terms, p = swarm_observability_p, so that the least observable pair dominates.
  std::string swarm_observability_pairs = defaults::nmpc::swarm_observability_pairs;
  std::string swarm_observability_form = defaults::nmpc::swarm_observability_form;
  double swarm_observability_p = defaults::nmpc::swarm_observability_p;
  // The swarm NMPC's solver (M > 2): "stagewise" (Ceres' Levenberg-Marquardt on the
  // block-tridiagonal normal equations of the stages) | "ceres" (ceres::Solve, as the pair's).
  std::string swarm_solver = defaults::nmpc::swarm_solver;
  // J_C (eq. 11): w_C * ||p_k - p~_k||^2; the task sets w_C (0 when there is none).
  // Remark 3: w_C scaled by tr(P0) / tr(P), capped at w_C
  bool w_C_follows_trace_P = defaults::nmpc::w_C_follows_trace_P;
  // J_U (eq. 12): w_U * ||u_k - u_{k-1}||^2.
  double w_U = defaults::nmpc::w_U;
  // Bounds (8c, 8d, 8e, 8f).
  Eigen::Vector3d x_lower{defaults::nmpc::x_lower.data()};
  Eigen::Vector3d x_upper{defaults::nmpc::x_upper.data()};
  // 8c applies while the estimate is uncertain (Remark 2): once the position covariance
  // trace is below this (m^2) the plan starts from the estimate itself, so that a pair that
  // has left the box sees it and 8f brings it back. 0 = always saturate (as printed).
  double saturate_above_trace_P = defaults::nmpc::saturate_above_trace_P;
  double d_safe = defaults::nmpc::d_safe;  // m
  double v_min = defaults::nmpc::v_min;  // m/s
  double v_max = defaults::nmpc::v_max;  // m/s
  double p_min = defaults::nmpc::p_min;  // m
  double p_max = defaults::nmpc::p_max;  // m
  // 8c is a constant block and 8e Ceres parameter bounds; 8b, 8d and 8f are penalty
  // residuals of these weights.
  double dynamics_weight = defaults::nmpc::dynamics_weight;  // on x_{k+1} - x_k - f dt (8b)
  double d_safe_weight = defaults::nmpc::d_safe_weight;  // on (d_safe - ||p_k||)+ (8d); 0 = no 8d
  // The swarm's first command through a barrier filter on 8d (safety_filter.hpp): no pair's
  // estimated distance falls faster than this rate (1/s) times its margin; 0 = off.
  double swarm_safety_rate = defaults::nmpc::swarm_safety_rate;
  // on p_k's excursion from stage k's box (8f), > 0
  double position_bound_weight = defaults::nmpc::position_bound_weight;
  // Solver.
  // per control step (1 = real-time iteration)
  int max_iterations = defaults::nmpc::max_iterations;
  // per control step, wall time cap (0: none, deterministic)
  double max_solve_ms = defaults::nmpc::max_solve_ms;
  double initial_trust_region_radius = defaults::nmpc::initial_trust_region_radius;
  // Ceres' projected line search along each trust-region step of this bounded (8e) problem:
  // step sizes tried (0 = none: the projected step is accepted or rejected as it is) and
  // the interpolation between them. Cubic evaluates the gradient, i.e. all Jacobians, at
  // each trial point; quadratic only costs (measured: docs/nmpc.md "The line search").
  int line_search_iterations = defaults::nmpc::line_search_iterations;
  // "quadratic" | "cubic"
  std::string line_search_interpolation = defaults::nmpc::line_search_interpolation;
  // Warm start of the states: "shift" = the previous plan's states moved with its inputs and
  // translated to start at the new x_0, their dynamics gaps (8b) kept, so that one iteration
  // a step carries on from the last; "roll_out" = rolled out from x_0 with the moved inputs
  // (gaps closed, which undoes part of every iteration: docs/nmpc.md).
  std::string warm_start_states = defaults::nmpc::warm_start_states;
};

}  // namespace obsloc
