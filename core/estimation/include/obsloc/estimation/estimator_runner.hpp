// The one estimator driver: what the in-process trial, replay and the live estimator node all
// run, so that every estimator option (the fusion lag included) behaves the same in all
// three, and a replay of a trial's log applies the very same predictions and updates.
//
// Each call of advance() moves the estimate to a new time (microseconds): the velocities of
// the interval (held constant over it) and, if there is one, a range at its end. The first
// call only starts the clock (the configured initial estimate stands at that time). An
// interval that is a whole number of trial.dt steps goes through the FusionHorizon step by
// step (with estimator.fusion_lag > 0, fused lag steps late with the measurements' own time
// stamps); any other interval (a recording's own clock) is predicted in sub-steps of at
// most trial.dt, which needs fusion_lag 0. Ranges may be missing for any number of steps:
// the estimate then only predicts, says so (no range used), and the runner counts the outage.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/estimation/fusion_horizon.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

struct EstimatorRunnerStats {
  long estimates = 0;            // advance() calls (the first one included)
  long prediction_substeps = 0;  // predictions (of one step or one sub-step)
  long split_intervals = 0;      // intervals longer than trial.dt, split into steps
  long ranges_used = 0;          // range updates applied (bank: always, once started)
  long ranges_gated = 0;         // ranges the Mahalanobis gate rejected
  long estimates_without_range = 0;
  long range_outages = 0;        // times no range came for longer than range_stale_s
  double longest_range_gap_s = 0.0;  // longest interval between ranges (or from the start)
  double longest_interval_s = 0.0;   // longest interval between two advance() calls
};

// When what arrives at advance()'s time was measured (utime, us), if earlier: a delayed
// measurement (the in-process trial knows; a message carries only its arrival time).
struct MeasurementTimes {
  std::optional<std::int64_t> velocities;  // the velocities are of the step ending then
  std::optional<std::int64_t> range;
};

class EstimatorRunner {
 public:
  // dt: trial.dt (s), the step of the filter; range_stale_s: a range silence longer than this
  // (message time) is an outage.
  EstimatorRunner(const EstimatorParams& estimator, const EkfParams& ekf, double dt,
                  double range_stale_s = 0.5);

  // Moves the estimate to `utime` (> the current one once started; throws
  // std::invalid_argument otherwise, or for an interval off the trial.dt grid with a fusion
  // lag). u: both robots' measured inputs over the interval; dh = h_j - h_i for the range
  // model; range: a range that arrived at `utime`, if any (both corrected by the known
  // calibration, estimator.calibration, before use); commanded: the velocities
  // commanded over the interval (the fusion horizon predicts with them where measured ones
  // have not arrived; default u).
  MeasurementUpdate advance(std::int64_t utime, const Input& u_measured, double dh,
                            std::optional<double> range_measured,
                            const MeasurementTimes& measured = {},
                            const std::optional<Input>& commanded = std::nullopt);

  bool started() const { return started_; }
  std::int64_t utime() const { return utime_; }
  // The estimate of now (the fusion horizon's, predicted from its lag to now).
  const State& state() const { return fusion_.state(); }
  const Covariance& covariance() const { return fusion_.covariance(); }
  int hypotheses() const { return fusion_.hypotheses(); }
  long restarts() const { return fusion_.restarts(); }
  const FusionHorizon& fusion() const { return fusion_; }
  // The range update of the last advance() (none if it fused no range).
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
  // The FusionHorizon step of a time on the grid from the start, or none if off the grid.
  std::optional<std::int64_t> grid_step(std::int64_t utime) const;

  EkfParams ekf_;  // the range noise and gate
  SensorCalibration calibration_;  // applied to u and the range first
  FusionHorizon fusion_;
  std::int64_t step_us_;
  std::int64_t stale_us_;
  bool started_ = false;
  std::int64_t start_utime_ = 0;
  std::int64_t step_ = 0;  // the fusion horizon's step of utime_ (on the grid)
  std::int64_t utime_ = 0;
  std::int64_t last_range_utime_ = 0;  // or the start time
  bool stale_ = false, outage_started_ = false, outage_ended_ = false;
  MeasurementUpdate last_update_;
  EstimatorRunnerStats stats_;
};

}  // namespace obsloc
