// Gaussian-sum bank of EKFs: start, weight, prune, merge.
#include "obsloc/estimation/ekf_bank.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "obsloc/model/angles.hpp"

namespace obsloc {

std::unique_ptr<RelativeEstimator> make_estimator(const EstimatorParams& estimator,
                                                  const EkfParams& ekf) {
  if (ekf.bias_states && ekf.calibration_states) {
    throw std::invalid_argument("ekf.bias_states and ekf.calibration_states: choose one");
  }
  if (estimator.kind == "single") {
    if (ekf.calibration_states) return std::make_unique<SingleFilter<CalibratingEkf>>(ekf);
    if (ekf.bias_states) return std::make_unique<SingleFilter<BiasAugmentedEkf>>(ekf);
    return std::make_unique<SingleEkf>(ekf);
  }
  if (estimator.kind == "bank") {
    if (ekf.calibration_states) return std::make_unique<CalibratingEkfBank>(estimator, ekf);
    if (ekf.bias_states) return std::make_unique<BiasEkfBank>(estimator, ekf);
    return std::make_unique<EkfBank>(estimator, ekf);
  }
  throw std::invalid_argument("unknown estimator kind '" + estimator.kind + "'");
}

template <class Filter>
FilterBank<Filter>::FilterBank(const EstimatorParams& params, const EkfParams& ekf)
    : params_(params), ekf_params_(ekf), prior_(ekf) {
  const auto n = static_cast<std::size_t>(params.bearings * params.yaws);
  filters_.reserve(n + 1);
  log_weights_.reserve(n + 1);
  if (params.restart_median_nis > 0.0) {
    nis_window_.reserve(static_cast<std::size_t>(params.restart_window));
    nis_scratch_.reserve(static_cast<std::size_t>(params.restart_window));
  }
}

template <class Filter>
void FilterBank<Filter>::start(const RangeCircle& circle) {
  const double range = circle.range, dh = circle.dh;
  const double r = std::sqrt(std::max(0.0, range * range - dh * dh));
  const double bearing_std = kPi / params_.bearings;  // half the spacing
  const double yaw_std = kPi / params_.yaws;
  const double radial_std = std::max(3.0 * ekf_params_.range_std, 0.2);
  const double tangential_std = std::max(0.5, r * bearing_std);
  for (int b = 0; b < params_.bearings; ++b) {
    const double theta = 2.0 * kPi * b / params_.bearings;
    const Eigen::Vector2d radial(std::cos(theta), std::sin(theta));
    const Eigen::Vector2d tangential(-radial[1], radial[0]);
    Eigen::Matrix2d Pp = radial_std * radial_std * radial * radial.transpose() +
                         tangential_std * tangential_std * tangential * tangential.transpose();
    for (int y = 0; y < params_.yaws; ++y) {
      State x0;
      x0 << r * radial, wrap_angle(-kPi + 2.0 * kPi * (y + 0.5) / params_.yaws);
      Covariance P0 = Covariance::Zero();
      P0.topLeftCorner<2, 2>() = Pp;
      P0(2, 2) = yaw_std * yaw_std;
      Filter f(ekf_params_);
      f.reset(x0, P0);
      filters_.push_back(f);
      log_weights_.push_back(0.0);
    }
  }
  started_ = true;
}

template <class Filter>
void FilterBank<Filter>::predict(const Input& u, double dt) {
  if (!started_) {
    prior_.predict(u, dt);
    return;
  }
  for (auto& f : filters_) f.predict(u, dt);
}

template <class Filter>
MeasurementUpdate FilterBank<Filter>::update(const Measurement& z) {
  if (const std::optional<RangeCircle> circle = z.circle()) {
    last_circle_ = *circle;
  } else if (!started_) {
    return MeasurementUpdate{};  // the bank starts on a range circle
  }
  if (!started_) start(last_circle_);
  double max_lw = -1e300;
  updates_.resize(filters_.size());
  for (std::size_t m = 0; m < filters_.size(); ++m) {
    const MeasurementUpdate u = filters_[m].update(z);
    updates_[m] = u;
    // Likelihood of hypothesis m: N(innovation; 0, S); the NIS is capped so that one
    // outlier cannot kill the right hypothesis.
    if (u.used || u.gated) {
      const double nis = std::min(u.nis, params_.nis_cap);
      log_weights_[m] += -0.5 * (nis + std::log(u.innovation_variance));
    }
    if (m == 0 || log_weights_[m] > max_lw) max_lw = log_weights_[m];
  }
  for (double& lw : log_weights_) lw -= max_lw;
  ++range_count_;
  prune_and_merge();
  best_ = static_cast<std::size_t>(
      std::max_element(log_weights_.begin(), log_weights_.end()) - log_weights_.begin());
  // The best hypothesis' own update: its innovation, NIS and gate decision.
  const MeasurementUpdate reported = updates_[best_];
  gated_run_ = reported.gated ? gated_run_ + 1 : 0;
  if (params_.restart_median_nis > 0.0 &&
      ((reported.used && inconsistent(reported.nis)) || gated_run_ >= params_.restart_gated_run)) {
    // Start again on the last range's circle; the hypothesis that was reported stays among the
    // new ones, at the same weight, in case the inconsistency passes (an NLOS burst).
    const Filter kept = filters_[best_];
    filters_.clear();
    log_weights_.clear();
    start(last_circle_);
    filters_.push_back(kept);
    log_weights_.push_back(0.0);
    updates_.assign(filters_.size(), MeasurementUpdate{});
    best_ = filters_.size() - 1;
    nis_window_.clear();
    nis_next_ = 0;
    gated_run_ = 0;
    ++restarts_;
  }
  return reported;
}

template <class Filter>
bool FilterBank<Filter>::inconsistent(double nis) {
  const auto window = static_cast<std::size_t>(params_.restart_window);
  if (nis_window_.size() < window) {
    nis_window_.push_back(nis);
  } else {
    nis_window_[nis_next_] = nis;
    nis_next_ = (nis_next_ + 1) % window;
  }
  if (nis_window_.size() < window) return false;  // not enough ranges since the (re)start
  nis_scratch_.assign(nis_window_.begin(), nis_window_.end());
  const auto mid = nis_scratch_.begin() + static_cast<std::ptrdiff_t>(window / 2);
  std::nth_element(nis_scratch_.begin(), mid, nis_scratch_.end());
  return *mid > params_.restart_median_nis;
}

template <class Filter>
void FilterBank<Filter>::prune_and_merge() {
  std::size_t keep = 0;
  for (std::size_t m = 0; m < filters_.size(); ++m) {
    bool drop = log_weights_[m] < params_.prune_log_ratio;
    if (!drop && range_count_ % 10 == 0) {
      // Merge into an earlier kept hypothesis that has converged to the same place.
      for (std::size_t k = 0; k < keep; ++k) {
        Eigen::Vector3d d = filters_[k].state() - filters_[m].state();
        d[2] = wrap_angle(d[2]);
        if (d.cwiseAbs().maxCoeff() < params_.merge_distance) {
          log_weights_[k] = std::max(log_weights_[k], log_weights_[m]);
          drop = true;
          break;
        }
      }
    }
    if (!drop) {
      if (keep != m) {
        filters_[keep] = filters_[m];
        log_weights_[keep] = log_weights_[m];
        updates_[keep] = updates_[m];
      }
      ++keep;
    }
  }
  filters_.erase(filters_.begin() + static_cast<std::ptrdiff_t>(keep), filters_.end());
  log_weights_.resize(keep);
  updates_.resize(keep);
}

template <class Filter>
const State& FilterBank<Filter>::state() const { return started_ ? filters_[best_].state() : prior_.state(); }

template <class Filter>
const Covariance& FilterBank<Filter>::covariance() const {
  return started_ ? filters_[best_].covariance() : prior_.covariance();
}

template class FilterBank<RelativeEkf>;
template class FilterBank<BiasAugmentedEkf>;
template class FilterBank<CalibratingEkf>;

}  // namespace obsloc
