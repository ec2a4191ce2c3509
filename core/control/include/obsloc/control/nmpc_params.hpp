// Parameters of the observability-maximizing NMPC (paper section 3 and 4.1).
#pragma once

#include <Eigen/Core>

namespace obsloc {

struct NmpcParams {
  int horizon = 50;        // N stages
  double dt = 0.02;        // delta_t, s (T_f = N delta_t = 1 s)
  // J_O (eq. 10): w_O * (a_O / (|f_O| + eps_O))^2 per stage.
  double a_O = 0.021;
  double eps_O = 0.001;
  double w_O = 1.0;
  int observability_distance_power = 2;  // J_O on f_O / d^k; 0 = eq. 10 as printed (nmpc_costs.hpp)
  // J_C (eq. 11): w_C * ||p_k - p~_k||^2; the task sets w_C (0 when there is none).
  bool w_C_follows_trace_P = false;  // Remark 3: w_C scaled by tr(P0) / tr(P), capped at w_C
  // J_U (eq. 12): w_U * ||u_k - u_{k-1}||^2.
  double w_U = 0.0;
  // Bounds (8c, 8d, 8e, 8f).
  Eigen::Vector3d x_lower{-4.0, -4.0, -15.0};
  Eigen::Vector3d x_upper{4.0, 4.0, 15.0};
  // 8c applies while the estimate is uncertain (Remark 2): once the position covariance
  // trace is below this (m^2) the plan starts from the estimate itself, so that a pair that
  // has left the box sees it and 8f brings it back. 0 = always saturate (as printed).
  double saturate_above_trace_P = 0.25;
  double d_safe = 0.1;     // m
  double v_min = -2.0;     // m/s
  double v_max = 2.0;      // m/s
  double p_min = -4.0;     // m
  double p_max = 4.0;      // m
  // 8c is a constant block and 8e Ceres parameter bounds; 8b, 8d and 8f are penalty
  // residuals of these weights.
  double dynamics_weight = 1e4;        // on x_{k+1} - x_k - f dt (8b)
  double d_safe_weight = 1e6;          // on (d_safe - ||p_k||)+ (8d); 0 = no 8d
  double position_bound_weight = 1e4;  // on p_k's excursion from stage k's box (8f), > 0
  // Solver.
  int max_iterations = 1;       // per control step (1 = real-time iteration)
  double max_solve_ms = 0.0;    // per control step, wall time cap (0: none, deterministic)
  double initial_trust_region_radius = 1e4;
  // Ceres' projected line search along each trust-region step of this bounded (8e) problem:
  // step sizes tried (0 = none: the projected step is accepted or rejected as it is) and
  // the interpolation between them. Cubic evaluates the gradient, i.e. all Jacobians, at
  // each trial point; quadratic only costs (measured: docs/nmpc.md "The line search").
  int line_search_iterations = 4;
  bool line_search_quadratic = true;  // false: cubic
  // Warm start of the states: true = the previous plan's states moved with its inputs and
  // translated to start at the new x_0, their dynamics gaps (8b) kept, so that one iteration
  // a step carries on from the last; false = rolled out from x_0 with the moved inputs (gaps
  // closed, which undoes part of every iteration: docs/nmpc.md).
  bool warm_start_shift_states = true;
};

}  // namespace obsloc
