// A trial's per-step values kept in memory (the Python module's run_trial returns them as
// arrays): what its log's channels carry, without a log.
#pragma once

#include <cstddef>
#include <vector>

#include "obsloc/model/types.hpp"

namespace obsloc {

// N = trial.steps(). Indexed by step k: t, truth, estimate and covariance at k = 0..N (N + 1
// values); what the controller commanded for step k -> k+1 and reported, and what was measured
// over it and fused at k + 1, at k = 0..N-1 (N values).
struct TrialSeries {
  std::vector<double> t;                   // s, k * dt
  std::vector<State> truth;                // [x_ij, y_ij, psi_ij], psi wrapped
  std::vector<State> estimate;             // the estimator's (the bank's most likely hypothesis)
  std::vector<Covariance> covariance;      // its P
  std::vector<Input> command;              // u_k = [vix, viy, ri, vjx, vjy, rj]
  std::vector<double> f_O;                 // the controller's status: eq. 6 at its command
  std::vector<double> solve_ms;            // its solve time (NMPC; 0 for the others)
  std::vector<Input> measured_velocities;  // odometry arriving at k + 1 (noisy, after faults)
  std::vector<double> range;               // m, the range arriving at k + 1; NaN if none came
  std::vector<double> dh;                  // m, h_j - h_i at k + 1 (eq. 2)

  // Room for a trial of `steps` steps.
  void reserve(int steps) {
    const auto n = static_cast<std::size_t>(steps);
    t.reserve(n + 1);
    for (auto* v : {&truth, &estimate}) v->reserve(n + 1);
    covariance.reserve(n + 1);
    for (auto* v : {&command, &measured_velocities}) v->reserve(n);
    for (auto* v : {&f_O, &solve_ms, &range, &dh}) v->reserve(n);
  }
};

}  // namespace obsloc
