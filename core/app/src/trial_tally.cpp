// Gathering a run's figures.
#include "obsloc/app/trial_tally.hpp"

#include <algorithm>
#include <cmath>

#include "obsloc/model/angles.hpp"
#include "obsloc/sim/metrics.hpp"

namespace obsloc {

TrialTally::TrialTally(const Config& config)
    : metrics_(config.metrics), circle_start_(config.task.circle_start) {}

void TrialTally::estimate(double t, const State& estimate, const State& truth) {
  Eigen::Vector3d e = estimate - truth;
  e[2] = wrap_angle(e[2]);
  const double d = truth.head<2>().norm();
  min_distance_ = times_.empty() ? d : std::min(min_distance_, d);
  times_.push_back(t);
  errors_.push_back(e);
}

void TrialTally::command(const Input& u) {
  max_abs_input_ = std::max({max_abs_input_, std::abs(u[kVix]), std::abs(u[kViy]),
                             std::abs(u[kVjx]), std::abs(u[kVjy])});
}

void TrialTally::status(const std::string& controller, const ControllerStatus& s) {
  if (controller == "nmpc") solve_ms_.push_back(s.solve_ms);
  iterations_sum_ += s.iterations;
  ++statuses_;
  solver_failures_ = std::max(solver_failures_, s.solver_failures);  // a running count
  max_violation_dynamics_ = std::max(max_violation_dynamics_, s.max_violation_dynamics);
  max_violation_d_safe_ = std::max(max_violation_d_safe_, s.max_violation_d_safe);
  max_violation_position_ = std::max(max_violation_position_, s.max_violation_position);
}

void TrialTally::tracking(double t, const Eigen::Vector2d& truth,
                          const Eigen::Vector2d& reference) {
  const int phase = t < circle_start_ ? 0 : 1;
  track_sq_[phase] += (truth - reference).squaredNorm();
  ++track_n_[phase];
}

void TrialTally::fill(TrialResult& r) const {
  r.metrics = compute_metrics(times_, errors_, metrics_);
  r.min_distance = min_distance_;
  r.max_abs_input = max_abs_input_;
  r.solver_failures = solver_failures_;
  r.iterations_mean = statuses_ > 0 ? iterations_sum_ / static_cast<double>(statuses_) : 0.0;
  r.max_violation_dynamics = max_violation_dynamics_;
  r.max_violation_d_safe = max_violation_d_safe_;
  r.max_violation_position = max_violation_position_;
  if (!solve_ms_.empty()) {
    r.solve_ms = SolveStats{percentile(solve_ms_, 0.5), percentile(solve_ms_, 0.99),
                            *std::max_element(solve_ms_.begin(), solve_ms_.end())};
  }
  if (track_n_[0] > 0) r.tracking_rmse_before = std::sqrt(track_sq_[0] / track_n_[0]);
  if (track_n_[1] > 0) r.tracking_rmse_after = std::sqrt(track_sq_[1] / track_n_[1]);
}

}  // namespace obsloc
