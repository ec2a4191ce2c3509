// The estimator on a clock of message times: what the live estimator node and replay both
// run, so that a live run, a replay of its recording and the in-process trial apply the very
// same predictions and range updates.
//
// Each call of advance() moves the estimate to a new time (microseconds): a prediction over
// the elapsed interval with the given inputs (held constant over it, split into sub-steps of
// at most trial.dt), then the range update if there is a range. The first call only starts
// the clock (the configured initial estimate stands at that time). Ranges may be missing for
// any number of steps: the estimate then only predicts, says so (range_used = false in its
// message), and the runner counts the outage. Messages are fused at the time they carry, which
// is their arrival time (the simulator node publishes delayed measurements when they arrive):
// estimator.fusion_lag (fusion_horizon.hpp) is not applied here, only in run_trial.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "obsloc/io/config.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/relative_estimate_t.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

struct EstimatorRunnerStats {
  long estimates = 0;            // advance() calls (the first one included)
  long prediction_substeps = 0;  // predict() calls
  long split_intervals = 0;      // intervals longer than trial.dt, split into sub-steps
  long ranges_used = 0;          // range updates applied (bank: always, once started)
  long ranges_gated = 0;         // ranges the Mahalanobis gate rejected
  long estimates_without_range = 0;
  long range_outages = 0;        // times no range came for longer than range_stale_s
  double longest_range_gap_s = 0.0;  // longest interval between ranges (or from the start)
  double longest_interval_s = 0.0;   // longest interval between two advance() calls
};

class EstimatorRunner {
 public:
  // range_stale_s: a range silence longer than this (message time) is an outage.
  explicit EstimatorRunner(const Config& config, double range_stale_s = 0.5);

  // Moves the estimate to `utime` (> the current one once started; throws
  // std::invalid_argument otherwise). u: both robots' measured inputs over the interval;
  // dh = h_j - h_i for the range model; range: a range at `utime`, if any.
  MeasurementUpdate advance(std::int64_t utime, const Input& u, double dh, std::optional<double> range);

  bool started() const { return started_; }
  std::int64_t utime() const { return utime_; }
  const RelativeEstimator& estimator() const { return *estimator_; }
  // The RELATIVE_ESTIMATE message of the current estimate, with the last advance()'s update.
  relative_estimate_t message() const;
  const MeasurementUpdate& last_update() const { return last_update_; }

  // True while the last range (or the start) is more than range_stale_s in the past.
  bool range_stale() const { return stale_; }
  // Set by the advance() that started / ended an outage (for the node's log lines).
  bool outage_started() const { return outage_started_; }
  bool outage_ended() const { return outage_ended_; }
  // Message-time length of the range gap up to now (s).
  double range_gap_s() const;

  const EstimatorRunnerStats& stats() const { return stats_; }

 private:
  std::unique_ptr<RelativeEstimator> estimator_;
  EkfParams ekf_;  // the range noise and gate
  std::int64_t max_step_us_;
  std::int64_t stale_us_;
  bool started_ = false;
  std::int64_t utime_ = 0;
  std::int64_t last_range_utime_ = 0;  // or the start time
  bool stale_ = false, outage_started_ = false, outage_ended_ = false;
  MeasurementUpdate last_update_;
  EstimatorRunnerStats stats_;
};

}  // namespace obsloc
