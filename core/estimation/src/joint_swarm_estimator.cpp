// The joint EKF over the joined followers, and the hand-over from the pair estimators.
#include "obsloc/estimation/joint_swarm_estimator.hpp"

#include <Eigen/Cholesky>

#include "obsloc/estimation/measurement_update.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

JointSwarmEstimator::JointSwarmEstimator(int robots, const EstimatorParams& estimator,
                                         const EkfParams& ekf)
    : ekf_(ekf),
      star_(robots, estimator, ekf),
      joined_(static_cast<std::size_t>(robots), false),
      joined_restarts_(static_cast<std::size_t>(robots), 0),
      X_(Eigen::VectorXd::Zero(3 * (robots - 1))),
      P_(Eigen::MatrixXd::Zero(3 * (robots - 1), 3 * (robots - 1))),
      A_(Eigen::MatrixXd::Zero(3 * (robots - 1), 3 * (robots - 1))),
      G_(Eigen::MatrixXd::Zero(3 * (robots - 1), 3 * robots)),
      Qw_(Eigen::MatrixXd::Zero(3 * robots, 3 * robots)) {
  joined_[0] = true;
  for (int k = 1; k < robots; ++k) {
    X_.segment<3>(block(k)) = ekf.initial_state;
    P_.block<3, 3>(block(k), block(k)) = ekf.P0_diag.asDiagonal();
  }
  const double qv = ekf.velocity_std * ekf.velocity_std, qr = ekf.yaw_rate_std * ekf.yaw_rate_std;
  for (int r = 0; r < robots; ++r) Qw_.diagonal().segment<3>(3 * r) << qv, qv, qr;
}

State JointSwarmEstimator::state(int k) const {
  return joined(k) ? State(X_.segment<3>(block(k))) : star_.state(k);
}

Covariance JointSwarmEstimator::covariance(int k) const {
  return joined(k) ? Covariance(P_.block<3, 3>(block(k), block(k))) : star_.covariance(k);
}

void JointSwarmEstimator::predict(const std::vector<BodyVelocity>& v, double dt) {
  star_.predict(v, dt);
  // Eq. 3 for every follower's block; robot 0's input noise enters every block (G's first
  // three columns), follower k's only its own.
  for (int k = 1; k < robots(); ++k) {
    const Input u = pair_input(v[0], v[static_cast<std::size_t>(k)]);
    const State x = X_.segment<3>(block(k));
    const Eigen::Matrix<double, 3, 6> B = prediction_jacobian_input(x, u, dt);
    A_.block<3, 3>(block(k), block(k)) = prediction_jacobian_state(x, u, dt);
    G_.block<3, 3>(block(k), 0) = B.leftCols<3>();
    G_.block<3, 3>(block(k), 3 * k) = B.rightCols<3>();
    State next = predict_state(x, u, dt);
    next[2] = wrap_angle(next[2]);
    X_.segment<3>(block(k)) = next;
  }
  P_ = A_ * P_ * A_.transpose() + G_ * Qw_ * G_.transpose();
  P_ = (0.5 * (P_ + P_.transpose())).eval();
}

void JointSwarmEstimator::join(int k) {
  const Eigen::Index b = block(k);
  X_.segment<3>(b) = star_.state(k);
  P_.middleRows<3>(b).setZero();
  P_.middleCols<3>(b).setZero();
  P_.block<3, 3>(b, b) = star_.covariance(k);
  joined_[static_cast<std::size_t>(k)] = true;
  joined_restarts_[static_cast<std::size_t>(k)] = star_.pair(k).restarts();
}

MeasurementUpdate JointSwarmEstimator::fuse(const Eigen::RowVectorXd& H, double predicted,
                                            double range) {
  if (H.isZero()) return MeasurementUpdate{};
  // Only the value, variance and gate of this measurement are used; h and H are the joint's.
  const RangeMeasurement z = range_measurement(range, 0.0, ekf_);
  MeasurementUpdate out = gated_innovation<Eigen::Dynamic>(z, H, P_, predicted);
  if (out.gated) return out;
  const Eigen::VectorXd K = joseph_update<Eigen::Dynamic>(H, out.innovation_variance, z.variance(), P_);
  X_ += K * out.innovation;
  for (int k = 1; k < robots(); ++k) X_[block(k) + 2] = wrap_angle(X_[block(k) + 2]);
  out.used = true;
  return out;
}

MeasurementUpdate JointSwarmEstimator::update(const RobotPair& pair, double range,
                                              const std::vector<double>& heights) {
  MeasurementUpdate pair_update;
  if (pair.a == 0) {
    const int k = pair.b;
    pair_update = star_.update(pair, range, heights);
    const auto kk = static_cast<std::size_t>(k);
    if (joined_[kk] && star_.pair(k).restarts() != joined_restarts_[kk]) joined_[kk] = false;
    if (joined_[kk]) {
      // The pair estimator is the ambiguity's referee: a joint estimate it cannot explain is
      // put back to the pair's.
      const Eigen::Vector3d d = X_.segment<3>(block(k)) - star_.state(k);
      const Eigen::Vector3d e(d[0], d[1], wrap_angle(d[2]));
      const Eigen::Matrix3d S = P_.block<3, 3>(block(k), block(k)) + star_.covariance(k);
      if (e.dot(S.ldlt().solve(e)) > kDisagreeChi2) {
        ++reseeds_;
        joined_[kk] = false;
      }
    }
    if (!joined_[kk] && star_.hypotheses(k) == 1 && star_.ranges(k) > 0) {
      join(k);
      return pair_update;  // the range is in the pair estimate it joined with
    }
  }
  if (!joined_[static_cast<std::size_t>(pair.a)] || !joined_[static_cast<std::size_t>(pair.b)]) {
    return pair_update;  // a k-l range with a follower not yet joined is not used
  }
  Eigen::RowVectorXd H = Eigen::RowVectorXd::Zero(X_.size());
  double predicted = 0.0;
  if (pair.a == 0) {
    const State x = X_.segment<3>(block(pair.b));
    const double dh = heights[static_cast<std::size_t>(pair.b)] - heights[0];
    predicted = range_model(x, dh);
    H.segment<3>(block(pair.b)) = range_jacobian(x, dh);
  } else {
    const State xk = X_.segment<3>(block(pair.a)), xl = X_.segment<3>(block(pair.b));
    const double dh = heights[static_cast<std::size_t>(pair.b)] - heights[static_cast<std::size_t>(pair.a)];
    predicted = follower_range_model(xk, xl, dh);
    const FollowerRangeJacobian J = follower_range_jacobian(xk, xl, dh);
    H.segment<3>(block(pair.a)) = J.wrt_k;
    H.segment<3>(block(pair.b)) = J.wrt_l;
  }
  return fuse(H, predicted, range);
}

}  // namespace obsloc
