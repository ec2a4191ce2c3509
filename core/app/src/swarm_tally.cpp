// Gathering a swarm run's figures.
#include "obsloc/app/swarm_tally.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "obsloc/model/angles.hpp"
#include "obsloc/sim/metrics.hpp"

namespace obsloc {

SwarmTally::SwarmTally(const Config& config, int robots)
    : metrics_(config.metrics),
      robots_(robots),
      errors_(static_cast<std::size_t>(robots - 1)),
      nees_(static_cast<std::size_t>(robots - 1)) {
  const Task task(config.task);
  if (!task.active()) return;
  for (int k = 1; k < robots; ++k) slots_.emplace_back(config.task, formation_slot_angle(k, robots));
  slot_sq_.resize(static_cast<std::size_t>(robots - 1));
}

void SwarmTally::estimate(double t, int k, const State& x, const Covariance& P, const State& truth) {
  if (k == 1) times_.push_back(t);
  Eigen::Vector3d e = x - truth;
  e[2] = wrap_angle(e[2]);
  const auto kk = static_cast<std::size_t>(k - 1);
  errors_[kk].push_back(e);
  nees_[kk].push_back(e.dot(P.ldlt().solve(e)));
  if (!slots_.empty()) slot_sq_[kk].push_back((truth.head<2>() - slots_[kk].reference(t)).squaredNorm());
}

void SwarmTally::poses(const std::vector<Pose>& poses) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < poses.size(); ++a)
    for (std::size_t b = a + 1; b < poses.size(); ++b)
      d = std::min(d, std::hypot(poses[b].x - poses[a].x, poses[b].y - poses[a].y));
  min_distance_ = any_pose_ ? std::min(min_distance_, d) : d;
  any_pose_ = true;
}

void SwarmTally::fill(SwarmTrialResult& r) const {
  const double t_end = times_.empty() ? 0.0 : times_.back();
  double sq[3] = {0.0, 0.0, 0.0};
  r.followers.clear();
  r.converged = true;
  r.t_conv_slowest.reset();
  r.nees_mean = 0.0;
  r.min_distance = min_distance_;
  for (int k = 1; k < robots_; ++k) {
    const auto kk = static_cast<std::size_t>(k - 1);
    FollowerResult f;
    f.robot = k;
    f.metrics = compute_metrics(times_, errors_[kk], metrics_);
    if (f.metrics.converged_all()) {
      f.t_conv = std::max({*f.metrics.axis[0].t_conv, *f.metrics.axis[1].t_conv,
                           *f.metrics.axis[2].t_conv});
    }
    double n_sum = 0.0;
    long n = 0;
    for (std::size_t s = 0; s < times_.size(); ++s) {
      if (times_[s] > t_end - metrics_.last_window) {
        n_sum += nees_[kk][s];
        ++n;
      }
    }
    f.nees_mean = n > 0 ? n_sum / static_cast<double>(n) : 0.0;
    for (std::size_t a = 0; a < 3; ++a) sq[a] += f.metrics.axis[a].rmse_last * f.metrics.axis[a].rmse_last;
    r.converged = r.converged && f.t_conv.has_value();
    if (f.t_conv) r.t_conv_slowest = std::max(r.t_conv_slowest.value_or(0.0), *f.t_conv);
    r.nees_mean += f.nees_mean / static_cast<double>(robots_ - 1);
    r.followers.push_back(f);
  }
  if (!r.converged) r.t_conv_slowest.reset();
  for (int a = 0; a < 3; ++a) r.rmse_pooled[a] = std::sqrt(sq[a] / static_cast<double>(robots_ - 1));
  r.tracking_rmse_after_conv.reset();
  r.tracking_rmse_last.reset();
  r.tracking_max_last.reset();
  if (slots_.empty() || times_.empty()) return;
  // Sums of squared slot distances, their count and the largest distance.
  struct Sums {
    double sq = 0.0, max = 0.0;
    long n = 0;
    void add(double d2) {
      sq += d2;
      max = std::max(max, std::sqrt(d2));
      ++n;
    }
    std::optional<double> rmse() const { return n > 0 ? std::optional<double>(std::sqrt(sq / n)) : std::nullopt; }
  };
  const double window_start = t_end - metrics_.last_window;
  Sums after, last;
  for (std::size_t kk = 0; kk < r.followers.size(); ++kk) {
    Sums own;
    for (std::size_t s = 0; s < times_.size(); ++s) {
      const double d2 = slot_sq_[kk][s];
      if (r.t_conv_slowest && times_[s] >= *r.t_conv_slowest) after.add(d2);
      if (times_[s] > window_start) {  // the window of the RMSE and NEES above
        own.add(d2);
        last.add(d2);
      }
    }
    r.followers[kk].tracking_rmse_last = own.rmse();
  }
  r.tracking_rmse_after_conv = after.rmse();
  r.tracking_rmse_last = last.rmse();
  if (last.n > 0) r.tracking_max_last = last.max;
}

}  // namespace obsloc
