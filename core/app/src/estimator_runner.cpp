// The estimator on a clock of message times (live estimator node, replay).
#include "obsloc/app/estimator_runner.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/messages.hpp"

namespace obsloc {

EstimatorRunner::EstimatorRunner(const Config& config, double range_stale_s)
    : estimator_(make_estimator(config.estimator, config.ekf)),
      ekf_(config.ekf),
      max_step_us_(std::max<std::int64_t>(1, std::llround(config.trial.dt * 1e6))),
      stale_us_(std::max<std::int64_t>(0, std::llround(range_stale_s * 1e6))) {}

MeasurementUpdate EstimatorRunner::advance(std::int64_t utime, const Input& u, double dh,
                                     std::optional<double> range) {
  outage_started_ = outage_ended_ = false;
  if (!started_) {
    started_ = true;
    utime_ = utime;
    last_range_utime_ = utime;
  } else {
    if (utime <= utime_) {
      throw std::invalid_argument("EstimatorRunner: time " + std::to_string(utime) +
                                  " us is not after " + std::to_string(utime_) + " us");
    }
    const std::int64_t span = utime - utime_;
    if (span > kMaxPredictionIntervalUs) {
      throw std::invalid_argument("EstimatorRunner: time " + std::to_string(utime) + " us is " +
                                  std::to_string(span / 1'000'000) + " s after the previous " +
                                  std::to_string(utime_) +
                                  " us (more than 3600 s: a broken clock or a corrupt time)");
    }
    stats_.longest_interval_s = std::max(stats_.longest_interval_s, static_cast<double>(span) * 1e-6);
    // Sub-steps of at most trial.dt. One step: dt = span / 1e6 exactly as the trial's dt
    // (utime is llround(k dt 1e6), so span / 1e6 is the double nearest to dt).
    const std::int64_t n = (span + max_step_us_ - 1) / max_step_us_;
    if (n > 1) ++stats_.split_intervals;
    std::int64_t done = 0;
    for (std::int64_t k = 1; k <= n; ++k) {
      const std::int64_t to = span * k / n;  // integer split: the sub-steps sum to span
      estimator_->predict(u, static_cast<double>(to - done) / 1e6);
      done = to;
      ++stats_.prediction_substeps;
    }
    utime_ = utime;
  }
  MeasurementUpdate update;
  if (range) {
    update = estimator_->update(range_measurement(*range, dh, ekf_));
    if (update.used) ++stats_.ranges_used;
    if (update.gated) ++stats_.ranges_gated;
    stats_.longest_range_gap_s =
        std::max(stats_.longest_range_gap_s, static_cast<double>(utime - last_range_utime_) * 1e-6);
    last_range_utime_ = utime;
    if (stale_) {
      stale_ = false;
      outage_ended_ = true;
    }
  } else {
    ++stats_.estimates_without_range;
    const std::int64_t gap = utime - last_range_utime_;
    stats_.longest_range_gap_s = std::max(stats_.longest_range_gap_s, static_cast<double>(gap) * 1e-6);
    if (!stale_ && gap > stale_us_) {
      stale_ = true;
      outage_started_ = true;
      ++stats_.range_outages;
    }
  }
  ++stats_.estimates;
  last_update_ = update;
  return update;
}

double EstimatorRunner::range_gap_s() const {
  return static_cast<double>(utime_ - last_range_utime_) * 1e-6;
}

relative_estimate_t EstimatorRunner::message() const {
  return estimate_message(utime_, *estimator_, last_update_);
}

}  // namespace obsloc
