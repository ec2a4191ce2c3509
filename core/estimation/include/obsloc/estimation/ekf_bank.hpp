// A bank of relative EKFs (a Gaussian-sum filter) against the discrete ambiguities of
// range-only localization: at the first range the bank starts one EKF per (bearing, yaw)
// hypothesis on the range circle, weights each by its range likelihood, prunes the unlikely
// and merges the coincident, and reports the most likely one. The filter of a hypothesis is
// the paper's RelativeEkf, BiasAugmentedEkf with odometry-bias states (ekf.bias_states), or
// CalibratingEkf with sensor-calibration states (ekf.calibration_states).
#pragma once

#include <vector>

#include "obsloc/estimation/bias_ekf.hpp"
#include "obsloc/estimation/calibrating_ekf.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/estimator.hpp"

namespace obsloc {

template <class Filter>
class FilterBank final : public RelativeEstimator {
 public:
  FilterBank(const EstimatorParams& params, const EkfParams& ekf);

  void predict(const Input& u_measured, double dt) override;
  // Before the first range the bank cannot start: other measurements are not fused until then.
  MeasurementUpdate update(const Measurement& z) override;
  const State& state() const override;
  const Covariance& covariance() const override;
  int hypotheses() const override { return started_ ? static_cast<int>(filters_.size()) : 1; }
  long restarts() const override { return restarts_; }

  // Log-weights of the live hypotheses (max = 0), for tests and logs.
  const std::vector<double>& log_weights() const { return log_weights_; }

 private:
  void start(const RangeCircle& circle);
  void prune_and_merge();
  // Records the reported hypothesis' NIS; true when the window's median says restart.
  bool inconsistent(double nis);

  EstimatorParams params_;
  EkfParams ekf_params_;
  Filter prior_;  // before the first range: the configured initial estimate
  bool started_ = false;
  RangeCircle last_circle_;  // of the last range: where a (re)start puts the hypotheses
  std::vector<Filter> filters_;
  std::vector<double> log_weights_;
  std::vector<MeasurementUpdate> updates_;  // each hypothesis' last range update
  std::size_t best_ = 0;
  long range_count_ = 0;
  std::vector<double> nis_window_;  // ring of the last restart_window NIS values
  std::size_t nis_next_ = 0;
  std::vector<double> nis_scratch_;
  int gated_run_ = 0;  // ranges in a row the reported hypothesis' gate rejected
  long restarts_ = 0;
};

using EkfBank = FilterBank<RelativeEkf>;
using BiasEkfBank = FilterBank<BiasAugmentedEkf>;
using CalibratingEkfBank = FilterBank<CalibratingEkf>;

// The single-EKF estimator of the paper, behind the same interface.
template <class Filter>
class SingleFilter final : public RelativeEstimator {
 public:
  explicit SingleFilter(const EkfParams& ekf) : ekf_(ekf) {}
  void predict(const Input& u, double dt) override { ekf_.predict(u, dt); }
  MeasurementUpdate update(const Measurement& z) override { return ekf_.update(z); }
  const State& state() const override { return ekf_.state(); }
  const Covariance& covariance() const override { return ekf_.covariance(); }
  int hypotheses() const override { return 1; }

 private:
  Filter ekf_;
};

using SingleEkf = SingleFilter<RelativeEkf>;

}  // namespace obsloc
