// The delayed fusion horizon: buffer by time stamp, fuse at now - lag, predict to now.
#include "obsloc/estimation/fusion_horizon.hpp"

#include <stdexcept>
#include <string>
#include <utility>

#include "obsloc/estimation/range_measurement.hpp"

namespace obsloc {

FusionHorizon::FusionHorizon(std::unique_ptr<RelativeEstimator> filter, const EkfParams& ekf,
                             int lag_steps, double dt)
    : filter_(std::move(filter)), lag_(lag_steps), dt_(dt), output_(ekf) {
  if (lag_steps < 0) {
    throw std::invalid_argument("FusionHorizon: negative lag of " + std::to_string(lag_steps) +
                                " steps");
  }
  output_.reset(filter_->state(), filter_->covariance());
}

MeasurementUpdate FusionHorizon::step(std::int64_t now, const Measurements& arrived,
                                const Input& commanded) {
  if (now != now_ + 1) {
    throw std::invalid_argument("FusionHorizon: step " + std::to_string(now) + " after step " +
                                std::to_string(now_) + " (steps come one by one)");
  }
  now_ = now;
  if (lag_ == 0) {  // fused on arrival, as current
    filter_->predict(arrived.velocities, dt_);
    horizon_ = now;
    return arrived.has_range
               ? filter_->update(range_measurement(arrived.range, arrived.height_j - arrived.height_i, output_.params()))
               : MeasurementUpdate{};
  }

  pending_.emplace_back();
  pending_.back().commanded = commanded;
  // A stamp in (horizon_, now_] has its slot; older is late; newer is impossible.
  auto slot = [&](std::int64_t stamp, const char* what) -> Pending* {
    if (stamp > now_) {
      throw std::invalid_argument(std::string("FusionHorizon: ") + what + " stamped step " +
                                  std::to_string(stamp) + " arrived at step " +
                                  std::to_string(now_) + " (from the future)");
    }
    if (stamp <= horizon_) return nullptr;
    return &pending_[static_cast<std::size_t>(stamp - horizon_ - 1)];
  };
  if (arrived.velocities_step > 0) {
    if (Pending* p = slot(arrived.velocities_step, "velocities")) {
      p->velocities = arrived.velocities;
      p->has_velocities = true;
    } else {
      ++stats_.late_velocities;
    }
  }
  if (arrived.has_range) {
    if (Pending* p = slot(arrived.range_step, "range")) {
      p->has_range = true;
      p->range = arrived.range;
      p->dh = arrived.height_j - arrived.height_i;
    } else {
      ++stats_.late_ranges;
    }
  }

  // Fuse the steps that are now lag_ behind.
  MeasurementUpdate update;
  while (horizon_ < now_ - lag_) {
    const Pending& p = pending_.front();
    if (!p.has_velocities) ++stats_.steps_on_command;
    filter_->predict(p.has_velocities ? p.velocities : p.commanded, dt_);
    if (p.has_range) update = filter_->update(range_measurement(p.range, p.dh, output_.params()));
    pending_.pop_front();
    ++horizon_;
  }

  // The estimate of now: the filter's, predicted over the steps after the horizon.
  output_.reset(filter_->state(), filter_->covariance());
  for (const Pending& p : pending_) output_.predict(p.has_velocities ? p.velocities : p.commanded, dt_);
  return update;
}

void FusionHorizon::predict_now(const Input& u_measured, double dt) {
  if (lag_ != 0) {
    throw std::invalid_argument(
        "FusionHorizon: estimator.fusion_lag needs message times on the trial.dt grid (an "
        "interval of " + std::to_string(dt) + " s is not a whole number of steps)");
  }
  filter_->predict(u_measured, dt);
}

MeasurementUpdate FusionHorizon::update_now(const Measurement& z) {
  if (horizon_ != now_) {
    throw std::invalid_argument("FusionHorizon: a measurement fused now, with the horizon " +
                                std::to_string(now_ - horizon_) + " steps behind");
  }
  MeasurementUpdate update = filter_->update(z);
  if (lag_ != 0) output_.reset(filter_->state(), filter_->covariance());
  return update;
}

const State& FusionHorizon::state() const {
  return lag_ == 0 ? filter_->state() : output_.state();
}

const Covariance& FusionHorizon::covariance() const {
  return lag_ == 0 ? filter_->covariance() : output_.covariance();
}

}  // namespace obsloc
