// The estimator on a clock of message times: steps of trial.dt through the fusion horizon,
// or sub-steps of a recording's own clock.
#include "obsloc/estimation/estimator_runner.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/model/steps.hpp"

namespace obsloc {

EstimatorRunner::EstimatorRunner(const EstimatorParams& estimator, const EkfParams& ekf,
                                 double dt, double range_stale_s)
    : ekf_(ekf),
      calibration_(estimator.calibration),
      fusion_(make_estimator(estimator, ekf), ekf, whole_steps(estimator.fusion_lag, dt), dt),
      step_us_(std::max<std::int64_t>(1, std::llround(dt * 1e6))),
      stale_us_(std::max<std::int64_t>(0, std::llround(range_stale_s * 1e6))) {}

MeasurementUpdate EstimatorRunner::advance(std::int64_t utime, const Input& u_measured,
                                           double dh, std::optional<double> range_measured,
                                           const MeasurementTimes& measured,
                                           const std::optional<Input>& commanded) {
  // The known calibration first (the identity changes nothing, bit for bit).
  const Input u = calibration_.corrected(u_measured);
  std::optional<double> range = range_measured;
  if (range) *range = calibration_.corrected_range(*range);
  outage_started_ = outage_ended_ = false;
  MeasurementUpdate update;
  if (!started_) {
    started_ = true;
    utime_ = utime;
    last_range_utime_ = utime;
    if (range) update = fusion_.update_now(range_measurement(*range, dh, ekf_));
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
    const std::int64_t n = (span + step_us_ - 1) / step_us_;
    if (n > 1) ++stats_.split_intervals;
    if (span % step_us_ == 0) {
      // On the step grid: n steps of trial.dt; what arrived belongs to the last one.
      const std::int64_t last = fusion_.now() + n;
      const auto stamp = [&](const std::optional<std::int64_t>& t) {
        if (!t) return last;
        return last - (utime - *t) / step_us_;  // FusionHorizon refuses a stamp in the future
      };
      for (std::int64_t k = fusion_.now() + 1; k <= last; ++k) {
        Measurements arrived;
        arrived.velocities = u;
        arrived.velocities_step = k;  // held over the interval: each step's own
        arrived.height_j = dh;        // dh = h_j - h_i with h_i = 0
        if (k == last) {
          arrived.velocities_step = stamp(measured.velocities);
          arrived.has_range = range.has_value();
          arrived.range = range.value_or(0.0);
          arrived.range_step = stamp(measured.range);
        }
        // With a lag, a step inside a long interval can fuse an earlier range: keep it.
        const MeasurementUpdate fused = fusion_.step(k, arrived, commanded.value_or(u));
        if (k == last || fused.used || fused.gated) update = fused;
        ++stats_.prediction_substeps;
      }
    } else {
      // Off the grid (a recording's own clock): n sub-steps of at most trial.dt that sum to
      // the interval (an integer split), then the range now.
      std::int64_t done = 0;
      for (std::int64_t k = 1; k <= n; ++k) {
        const std::int64_t to = span * k / n;
        fusion_.predict_now(u, static_cast<double>(to - done) / 1e6);
        done = to;
        ++stats_.prediction_substeps;
      }
      if (range) update = fusion_.update_now(range_measurement(*range, dh, ekf_));
    }
    utime_ = utime;
  }
  if (range) {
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

}  // namespace obsloc
