// Independent pair estimators, one per follower, each fed only the ranges between robot 0
// and its follower (ref. [16]'s swarm estimator); follower-follower ranges are not used.
#pragma once

#include <memory>
#include <vector>

#include "obsloc/estimation/swarm_estimator.hpp"

namespace obsloc {

class StarSwarmEstimator final : public SwarmEstimator {
 public:
  StarSwarmEstimator(int robots, const EstimatorParams& estimator, const EkfParams& ekf);

  std::string name() const override { return "star"; }
  void predict(const std::vector<BodyVelocity>& velocities, double dt) override;
  // A k-l range (k, l >= 1) is ignored: the returned update is unused.
  MeasurementUpdate update(const RobotPair& pair, double range,
                           const std::vector<double>& heights) override;
  int robots() const override { return static_cast<int>(pairs_.size()) + 1; }
  State state(int k) const override { return pair(k).state(); }
  Covariance covariance(int k) const override { return pair(k).covariance(); }
  int hypotheses(int k) const override { return pair(k).hypotheses(); }

  const RelativeEstimator& pair(int k) const { return *pairs_[static_cast<std::size_t>(k - 1)]; }
  long ranges(int k) const { return ranges_[static_cast<std::size_t>(k - 1)]; }

 private:
  EkfParams ekf_;
  std::vector<std::unique_ptr<RelativeEstimator>> pairs_;
  std::vector<long> ranges_;  // 0-k ranges fused per follower
};

}  // namespace obsloc
