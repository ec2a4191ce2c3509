// What every relative estimator offers the trial runner, the nodes and replay: a
// prediction from both robots' measured motion and an update from one measurement.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "obsloc/config/defaults.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/sensor_calibration.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// The longest interval one prediction may span (1 hour, in us): a longer one is a broken
// clock or a corrupt time, and predicting through it in trial.dt sub-steps would take hours.
inline constexpr std::int64_t kMaxPredictionIntervalUs = 3'600'000'000;

class RelativeEstimator {
 public:
  virtual ~RelativeEstimator() = default;
  virtual void predict(const Input& u_measured, double dt) = 0;
  virtual MeasurementUpdate update(const Measurement& z) = 0;  // eq. 4
  virtual const State& state() const = 0;
  virtual const Covariance& covariance() const = 0;
  virtual int hypotheses() const = 0;  // live hypotheses (1 for a single EKF)
  virtual long restarts() const { return 0; }  // times the estimator re-initialized itself
};

// The `estimator:` section of default.yaml.
struct EstimatorParams {
  // "bank": a Gaussian-sum bank of EKFs (below); "single": the paper's EKF from ekf.initial_state
  std::string kind = defaults::estimator::kind;
  // M > 2: "joint" or "star" (swarm_estimator.hpp)
  std::string swarm = defaults::estimator::swarm;
  // bank: initial hypotheses around the first range circle
  int bearings = defaults::estimator::bearings;
  // bank: initial relative-yaw hypotheses per bearing
  int yaws = defaults::estimator::yaws;
  // drop a hypothesis this far below the best
  double prune_log_ratio = defaults::estimator::prune_log_ratio;
  // a single range's weight update is capped at this NIS
  double nis_cap = defaults::estimator::nis_cap;
  // m and rad: hypotheses this close are merged
  double merge_distance = defaults::estimator::merge_distance;
  // Bank restart on inconsistent innovations: when the median NIS of the reported
  // hypothesis over its last `restart_window` fused ranges (not the gated ones) exceeds
  // `restart_median_nis`, the bank starts again on the current range circle, keeping that
  // hypothesis among the new ones. A consistent filter's median NIS is 0.45 (chi-square, 1
  // dof). It also restarts after `restart_gated_run` ranges in a row that the gate rejected
  // (the gate's lock-out: once the estimate is off, every range looks like an outlier);
  // make that longer than the NLOS bursts the gate is there for. 0: never. On by default
  // (the evidence: docs/results.md, "Deviations from the paper").
  double restart_median_nis = defaults::estimator::restart_median_nis;
  int restart_window = defaults::estimator::restart_window;
  int restart_gated_run = defaults::estimator::restart_gated_run;
  // s: fuse time-stamped measurements this far behind now, whole_steps(fusion_lag, dt) steps
  // (fusion_horizon.hpp); 0: on arrival, as current.
  double fusion_lag = defaults::estimator::fusion_lag;
  // The `calibration:` section: applied to every measurement before the filter (the pair's
  // estimator driver, estimator_runner.hpp).
  SensorCalibration calibration;
};

std::unique_ptr<RelativeEstimator> make_estimator(const EstimatorParams& estimator,
                                                  const EkfParams& ekf);

}  // namespace obsloc
