// Sensor faults the simulator can inject between the clean measurements and the estimator:
// range dropouts (independent, in bursts, and one outage window), non-line-of-sight (NLOS)
// range bursts with a positive bias, a range scale and offset (an uncalibrated UWB pair),
// range and odometry delays, constant odometry biases, and odometry scale errors (speed and
// yaw rate per robot, constant or drifting as a random walk). All off by default. (Lower range rates are `SimParams::range_period_steps`, not a fault here.)
//
// Every random decision comes from the trial seed's own fault stream (RngStream::kFaults),
// one sub-stream per fault, drawn every step whatever the controller does: turning a fault
// on changes neither the truth nor the sensor noise, nor another fault's sequence, and
// paired trials (same seed, either controller) see the same faults.
#pragma once

#include <cstdint>
#include <deque>

#include <Eigen/Core>

#include "obsloc/config/defaults.hpp"
#include "obsloc/model/measurements.hpp"
#include "obsloc/model/rng.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// The `faults:` section of default.yaml, in its units (s, 1/s); FaultInjector turns rates into
// per-step probabilities (rate * dt) and durations into whole steps of dt (whole_steps).
struct FaultParams {
  // Range dropouts: a range is lost with `dropout_probability`, independently, and every
  // range is lost during a burst. A burst starts at a step outside a burst with probability
  // `dropout_burst_rate` * dt and lasts `dropout_burst_duration`.
  double dropout_probability = defaults::faults::dropout_probability;
  double dropout_burst_rate = defaults::faults::dropout_burst_rate;          // 1/s
  double dropout_burst_duration = defaults::faults::dropout_burst_duration;  // s
  // NLOS bursts: starting like dropout bursts; during one every range is too long by one bias
  // drawn uniform in [nlos_bias[0], nlos_bias[1]) at its start (one reflected path).
  double nlos_burst_rate = defaults::faults::nlos_burst_rate;          // 1/s
  double nlos_burst_duration = defaults::faults::nlos_burst_duration;  // s
  Eigen::Vector2d nlos_bias{defaults::faults::nlos_bias.data()};       // m, [min, max]
  // Delays: the estimator receives at step k what was measured at step k - D, with its time
  // stamp (Measurements::velocities_step, range_step). With estimator.fusion_lag = 0 it fuses
  // them as current; a fusion lag >= D fuses them at their own time (fusion_horizon.hpp).
  // Before the first delayed measurement arrives there is no range and the velocities are
  // zeros stamped 0 (none yet).
  double range_delay = defaults::faults::range_delay;        // s
  double odometry_delay = defaults::faults::odometry_delay;  // s
  // Constant biases added to the measured [vx, vy, r] of robot i and robot j.
  Eigen::Vector3d velocity_bias_i{defaults::faults::velocity_bias_i.data()};  // m/s, m/s, rad/s
  Eigen::Vector3d velocity_bias_j{defaults::faults::velocity_bias_j.data()};
  // Odometry scale errors: robot i's measured [vx, vy] is speed_scale_i times the (noisy)
  // true one, its yaw rate yaw_rate_scale_i times; the same for j. With scale_walk_std > 0
  // each of the four scales drifts from its start as a random walk (std per sqrt(s)), kept
  // in [0.1, 10].
  double speed_scale_i = defaults::faults::speed_scale_i;
  double speed_scale_j = defaults::faults::speed_scale_j;
  double yaw_rate_scale_i = defaults::faults::yaw_rate_scale_i;
  double yaw_rate_scale_j = defaults::faults::yaw_rate_scale_j;
  double scale_walk_std = defaults::faults::scale_walk_std;  // 1/sqrt(s)
  // An uncalibrated range: the delivered range is range_scale * d + range_offset (d the noisy
  // range of eq. 2), before an NLOS bias; never below 0.
  double range_scale = defaults::faults::range_scale;
  double range_offset = defaults::faults::range_offset;  // m
  // One range outage: no range measured in [start, end) (s of trial time); [0, 0]: none.
  Eigen::Vector2d range_outage{defaults::faults::range_outage.data()};  // s

  bool any() const;  // some fault is on
};

class FaultInjector {
 public:
  // dt: the simulation step (s) the rates and durations are converted to.
  FaultInjector(const FaultParams& params, double dt, std::uint64_t trial_seed);

  // Turns the measurement taken at this step into the one delivered at this step. Call once
  // per step, in order.
  Measurements apply(const Measurements& measured);

  const FaultParams& params() const { return params_; }
  std::int64_t ranges_dropped() const { return dropped_; }  // ranges lost so far
  std::int64_t ranges_nlos() const { return nlos_; }        // ranges biased so far
  // The odometry scales now: [speed i, yaw rate i, speed j, yaw rate j].
  const Eigen::Vector4d& odometry_scales() const { return scales_; }

 private:
  struct DelayedRange {
    bool has_range = false;
    double range = 0.0;
    std::int64_t step = 0;
  };
  struct DelayedVelocities {
    Input velocities = Input::Zero();
    std::int64_t step = 0;  // 0: none yet
  };

  FaultParams params_;
  // params_ at steps of dt.
  double dropout_burst_start_probability_;
  int dropout_burst_steps_;
  double nlos_burst_start_probability_;
  int nlos_burst_steps_;
  int range_delay_steps_;
  int odometry_delay_steps_;
  double dt_;
  Rng dropout_rng_;
  Rng nlos_rng_;
  Rng scale_rng_;
  Eigen::Vector4d scales_;  // see odometry_scales()
  int dropout_burst_left_ = 0;  // steps of the current dropout burst still to come
  int nlos_burst_left_ = 0;
  double nlos_bias_ = 0.0;      // m, the current NLOS burst's bias
  std::deque<DelayedRange> range_queue_;
  std::deque<DelayedVelocities> odometry_queue_;
  std::int64_t dropped_ = 0;
  std::int64_t nlos_ = 0;
};

}  // namespace obsloc
