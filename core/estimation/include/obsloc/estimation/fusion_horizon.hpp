// The estimator on a delayed fusion horizon, for velocities and ranges that arrive late with
// their time stamps (the scheme of PX4's EKF2): the filter fuses each step's velocities and
// range at the step they were measured, `lag` steps behind now, once they have arrived; the
// estimate of now is the filter's predicted over the last `lag` steps by one EKF (eq. 3)
// with the velocities that have arrived for those steps, else the commanded ones.
//
// Exact for delays up to the lag: the filter sees what an undelayed one sees, lag steps
// later. A measurement that arrives after the horizon has passed its step is late: a late
// range is dropped, a step whose velocities are late was fused on the command; both counted.
// With lag 0 every measurement is fused on arrival, as current (the estimator as before).
// The prediction to now uses the three-state model: with ekf.bias_states the filter's bias
// estimate is not carried over the last lag steps (at most bias x lag, 0.1 m for 0.5 m/s
// over 0.2 s).
#pragma once

#include <cstdint>
#include <deque>
#include <memory>

#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/model/measurements.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

struct FusionHorizonStats {
  std::int64_t late_ranges = 0;        // arrived after their step was fused: dropped
  std::int64_t late_velocities = 0;    // arrived after their step was fused: unused
  std::int64_t steps_on_command = 0;   // filter steps predicted with the commanded velocities
};

class FusionHorizon {
 public:
  // lag_steps >= 0; dt: the step (s). Throws std::invalid_argument on a negative lag.
  FusionHorizon(std::unique_ptr<RelativeEstimator> filter, const EkfParams& ekf, int lag_steps,
                double dt);

  // Step `now` (1, 2, ... in order; throws std::invalid_argument otherwise): what arrived over
  // step now - 1 -> now, and the velocities commanded over it. Returns the range update the
  // filter applied at its horizon this step (none if none).
  MeasurementUpdate step(std::int64_t now, const Measurements& arrived, const Input& commanded);

  // Off the step grid (a recording's own clock), where a lag has no steps to count: a
  // prediction of the filter by dt seconds, and a measurement fused now. Both need the
  // horizon at now (lag 0, or nothing stepped yet); std::invalid_argument otherwise.
  void predict_now(const Input& u_measured, double dt);
  MeasurementUpdate update_now(const Measurement& z);

  // The estimate of now (the filter's own when the lag is 0).
  const State& state() const;
  const Covariance& covariance() const;
  int hypotheses() const { return filter_->hypotheses(); }
  long restarts() const { return filter_->restarts(); }

  const RelativeEstimator& filter() const { return *filter_; }  // at the horizon
  std::int64_t horizon() const { return horizon_; }  // the last step the filter fused
  std::int64_t now() const { return now_; }          // the last step given to step()
  int lag_steps() const { return lag_; }
  const FusionHorizonStats& stats() const { return stats_; }

 private:
  // What has arrived for one step after the horizon.
  struct Pending {
    Input commanded = Input::Zero();
    Input velocities = Input::Zero();
    bool has_velocities = false;
    bool has_range = false;
    double range = 0.0;
    double dh = 0.0;
  };

  std::unique_ptr<RelativeEstimator> filter_;
  int lag_;
  double dt_;
  std::int64_t now_ = 0;
  std::int64_t horizon_ = 0;
  std::deque<Pending> pending_;  // steps horizon_ + 1 ... now_
  RelativeEkf output_;           // the filter's estimate predicted to now
  FusionHorizonStats stats_;
};

}  // namespace obsloc
