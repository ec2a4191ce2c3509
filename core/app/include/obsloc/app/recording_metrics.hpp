// The figures that judge one long recording (docs/replay.md), beside the 40-s trial's metrics
// of `obsloc sim --json` (which ask "converged and stayed so to the end", last-5-s RMSE):
// when the estimate locked on (the start of its first 10 s inside the metrics thresholds),
// the fraction of time inside after that, RMSE over the whole run and after lock-on, the NEES
// against its 95 % chi-square band, the NIS, the longest range gap.
#pragma once

#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/io/estimates_csv.hpp"
#include "obsloc/sim/metrics.hpp"

namespace obsloc {

// s: an estimate has locked on when it stays inside the thresholds this long.
inline constexpr double kLockOnWindowS = 10.0;

// The chi-square distribution's CDF for 1 and 3 degrees of freedom in closed form:
// erf(sqrt(x/2)) and erf(sqrt(x/2)) - sqrt(2x/pi) exp(-x/2); 0 for x <= 0.
double chi_square_cdf(double x, int dof);
// Its p-quantile (0 < p < 1; dof 1 or 3), by bisection of the CDF to 1e-12 relative.
// Throws std::invalid_argument for other p or dof.
double chi_square_quantile(double p, int dof);

// A two-sided 95 % band of a chi-square variable: [q(0.025), q(0.975)].
struct ChiSquareBand {
  int dof = 3;
  double lower = 0.0, upper = 0.0;
};
ChiSquareBand chi_square_band_95(int dof);

struct AxisRmse {
  double x = 0.0, y = 0.0, psi = 0.0;
  double position = 0.0;  // sqrt(mean(err_x^2 + err_y^2))
  long samples = 0;
};

// Mean, median and the fraction of the values inside the band.
struct ConsistencySummary {
  double mean = 0.0, median = 0.0, inside_95 = 0.0;
  long samples = 0;
};

struct RecordingMetrics {
  double duration_s = 0.0;  // first to last row
  long rows = 0;
  long ranges = 0;           // rows with a range
  double longest_range_gap_s = 0.0;  // longest time between ranges (from the first row, to the last)
  ChiSquareBand nis_band;    // 1 dof
  ConsistencySummary nis;    // over the fused ranges (used or gated)
  // With ground truth:
  bool truth = false;
  long truth_samples = 0;
  std::optional<double> lock_on_s;            // start of the first kLockOnWindowS inside
  std::optional<double> inside_after_lock_on; // time-weighted fraction of [lock_on, end] inside
  AxisRmse rmse_all;
  std::optional<AxisRmse> rmse_after_lock_on;
  ChiSquareBand nees_band;   // 3 dof
  ConsistencySummary nees_all;
  std::optional<ConsistencySummary> nees_after_lock_on;
};

// Sets the row's truth, its error (x - truth, psi wrapped) and NEES (error' P^-1 error; none
// if P is not positive definite).
void set_truth(EstimateRow& row, const State& truth);

// `rows`: one follower's rows in time order (t increasing). A row is inside when |err_x| and
// |err_y| are <= position_threshold and |err_psi| <= yaw_threshold (as the trial's
// convergence). Lock-on: the first row of the first run of consecutive inside rows whose
// last row is kLockOnWindowS or more after its first (rows without truth neither break nor
// extend a run). The fraction inside after lock-on weighs each row after lock-on by the time
// since the previous row with truth.
RecordingMetrics recording_metrics(const std::vector<EstimateRow>& rows, const MetricsParams& params);

// The metrics as JSON (metrics.json "recording", replay.json "recording"): nulls for what has
// no value; without truth only the range and NIS figures.
nlohmann::ordered_json to_json(const RecordingMetrics& m);

}  // namespace obsloc
