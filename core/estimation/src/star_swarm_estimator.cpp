// One pair estimator per follower.
#include "obsloc/estimation/star_swarm_estimator.hpp"

#include <stdexcept>

#include "obsloc/estimation/range_measurement.hpp"

namespace obsloc {

StarSwarmEstimator::StarSwarmEstimator(int robots, const EstimatorParams& estimator,
                                       const EkfParams& ekf)
    : ekf_(ekf), ranges_(static_cast<std::size_t>(robots - 1), 0) {
  if (robots < 2 || robots > kMaxRobots) throw std::invalid_argument("swarm estimator: robots out of range");
  for (int k = 1; k < robots; ++k) pairs_.push_back(make_estimator(estimator, ekf));
}

void StarSwarmEstimator::predict(const std::vector<BodyVelocity>& v, double dt) {
  for (std::size_t k = 1; k <= pairs_.size(); ++k) pairs_[k - 1]->predict(pair_input(v[0], v[k]), dt);
}

MeasurementUpdate StarSwarmEstimator::update(const RobotPair& pair, double range,
                                             const std::vector<double>& heights) {
  if (pair.a != 0) return MeasurementUpdate{};
  const auto k = static_cast<std::size_t>(pair.b);
  ++ranges_[k - 1];
  return pairs_[k - 1]->update(range_measurement(range, heights[k] - heights[0], ekf_));
}

}  // namespace obsloc
