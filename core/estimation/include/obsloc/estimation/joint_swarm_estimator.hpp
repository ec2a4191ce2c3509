// The swarm's joint estimator: one EKF over the stacked states of all followers that have
// joined it, [x_01, y_01, psi_01, ..., x_0k, ...], predicted with every robot's odometry
// (robot 0's noise enters every follower's state: the cross-covariances) and updated by
// every range between joined robots: 0-k with eq. 2, k-l with follower_range_model. The
// range-only mirror ambiguity is resolved per follower by the pair estimators of
// StarSwarmEstimator, which keep running on the 0-k ranges: a follower joins once its pair
// estimator holds a single hypothesis, and is put back to the pair's estimate when the two
// disagree beyond a chi-square test or the pair estimator restarts.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "obsloc/estimation/star_swarm_estimator.hpp"

namespace obsloc {

class JointSwarmEstimator final : public SwarmEstimator {
 public:
  JointSwarmEstimator(int robots, const EstimatorParams& estimator, const EkfParams& ekf);

  std::string name() const override { return "joint"; }
  void predict(const std::vector<BodyVelocity>& velocities, double dt) override;
  MeasurementUpdate update(const RobotPair& pair, double range,
                           const std::vector<double>& heights) override;
  int robots() const override { return star_.robots(); }
  State state(int k) const override;
  Covariance covariance(int k) const override;
  int hypotheses(int k) const override { return star_.hypotheses(k); }

  bool joined(int k) const { return joined_[static_cast<std::size_t>(k)]; }
  long reseeds() const { return reseeds_; }  // followers put back to their pair estimate
  const Eigen::MatrixXd& joint_covariance() const { return P_; }

  // Chi-square, 3 dof, p = 0.001: joint and pair estimates of a follower further apart
  // than this (Mahalanobis, with both covariances) put it back to the pair's.
  static constexpr double kDisagreeChi2 = 16.27;

 private:
  static Eigen::Index block(int k) { return 3 * (k - 1); }
  void join(int k);
  MeasurementUpdate fuse(const Eigen::RowVectorXd& H, double predicted, double range);

  EkfParams ekf_;
  StarSwarmEstimator star_;
  std::vector<bool> joined_;        // per robot; robot 0 is always in
  std::vector<long> joined_restarts_;  // the pair estimator's restarts when k joined
  Eigen::VectorXd X_;
  Eigen::MatrixXd P_;
  Eigen::MatrixXd A_, G_, Qw_;  // prediction scratch: state and noise Jacobians, input noise
  long reseeds_ = 0;
};

}  // namespace obsloc
