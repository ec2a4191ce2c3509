// Choosing a swarm estimator by name.
#include "obsloc/estimation/swarm_estimator.hpp"

#include <stdexcept>

#include "obsloc/estimation/joint_swarm_estimator.hpp"
#include "obsloc/estimation/star_swarm_estimator.hpp"

namespace obsloc {

std::unique_ptr<SwarmEstimator> make_swarm_estimator(const std::string& kind, int robots,
                                                     const EstimatorParams& estimator,
                                                     const EkfParams& ekf) {
  if (ekf.calibration_states || !estimator.calibration.identity()) {
    throw std::invalid_argument(
        "sim.robots > 2: the sensor calibration (ekf.calibration_states, the calibration: "
        "section) is the pair's only");
  }
  if (kind == "joint") return std::make_unique<JointSwarmEstimator>(robots, estimator, ekf);
  if (kind == "star") return std::make_unique<StarSwarmEstimator>(robots, estimator, ekf);
  throw std::invalid_argument("swarm estimator must be 'joint' or 'star', not '" + kind + "'");
}

}  // namespace obsloc
