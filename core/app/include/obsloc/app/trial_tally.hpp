// The figures of a run against its ground truth, gathered the same way whether the run is
// the in-process trial, a replay of a recording or the evaluation of a live run: the
// estimate's error (for the convergence metrics), the closest approach, the commands, the
// controller's solve statistics and the formation task's tracking error.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "obsloc/app/trial.hpp"
#include "obsloc/control/controller.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

class TrialTally {
 public:
  explicit TrialTally(const Config& config);

  // The estimate at time t (s) against the relative truth.
  void estimate(double t, const State& estimate, const State& truth);
  // One commanded input u = [vix, viy, ri, vjx, vjy, rj].
  void command(const Input& u);
  // One step's controller status (solve times are kept for the NMPC only).
  void status(const std::string& controller, const ControllerStatus& s);
  // The formation task at time t: true and reference relative positions.
  void tracking(double t, const Eigen::Vector2d& truth, const Eigen::Vector2d& reference);

  bool has_estimates() const { return !times_.empty(); }
  // Fills r's metrics and figures (not its controller, seed, trial index or wall time).
  void fill(TrialResult& r) const;

 private:
  MetricsParams metrics_;
  double circle_start_;
  std::vector<double> times_;
  std::vector<Eigen::Vector3d> errors_;
  double min_distance_ = 0.0;
  double max_abs_input_ = 0.0;
  std::vector<double> solve_ms_;
  double iterations_sum_ = 0.0;
  long statuses_ = 0;
  int solver_failures_ = 0;
  double max_violation_dynamics_ = 0.0;
  double max_violation_d_safe_ = 0.0;
  double max_violation_position_ = 0.0;
  double track_sq_[2] = {0.0, 0.0};  // before and after circle_start
  int track_n_[2] = {0, 0};
};

}  // namespace obsloc
