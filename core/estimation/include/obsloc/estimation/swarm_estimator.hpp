// What every swarm estimator offers: robot 0's estimate of each follower k = 1..M-1, from
// every robot's measured motion and the ranges between any two robots.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/model/swarm.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

class SwarmEstimator {
 public:
  virtual ~SwarmEstimator() = default;
  virtual std::string name() const = 0;
  // velocities: every robot's measured [v^x, v^y, r] over the last dt seconds (eq. 3).
  virtual void predict(const std::vector<BodyVelocity>& velocities, double dt) = 0;
  // One range between pair.a and pair.b (m); heights: every robot's (m).
  virtual MeasurementUpdate update(const RobotPair& pair, double range,
                                   const std::vector<double>& heights) = 0;
  virtual int robots() const = 0;
  virtual State state(int k) const = 0;            // follower k's [x_0k, y_0k, psi_0k]
  virtual Covariance covariance(int k) const = 0;  // its 3x3 marginal
  virtual int hypotheses(int k) const = 0;         // live hypotheses behind it
};

// "star": one pair estimator (estimator.kind) per follower, fed only its 0-k ranges, the
// way of ref. [16]. "joint": the same pair estimators resolve each follower's ambiguity;
// a resolved follower joins one joint EKF over all joined followers, which fuses every range
// between joined robots (0-k and k-l) with the cross-covariances.
std::unique_ptr<SwarmEstimator> make_swarm_estimator(const std::string& kind, int robots,
                                                     const EstimatorParams& estimator,
                                                     const EkfParams& ekf);

}  // namespace obsloc
