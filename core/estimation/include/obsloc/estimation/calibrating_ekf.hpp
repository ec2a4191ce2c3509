// The relative EKF that calibrates the sensors online: z = [x_ij, y_ij, psi_ij, k_i, k_j,
// g_i, g_j, b] of model/calibration_model.hpp (each robot's speed and yaw-rate gain, the
// range offset), eq. 3 on calibrated_dynamics, eq. 4 with h = d + b for a range (any other
// measurement does not see b). The gains start at 1 and the offset at 0 with their priors
// (the `ekf:` keys gain_*, range_offset_*) and follow slow drifts as random walks. Against
// odometry wrong by a scale and a biased radio (docs/faults.md); a range scale cannot be
// told apart from the speed gains and must be known (sensor_calibration.hpp).
// The interface is RelativeEkf's: state() and covariance() are the [x, y, psi] part.
#pragma once

#include <Eigen/Core>

#include "obsloc/estimation/ekf.hpp"
#include "obsloc/model/calibration_model.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

class CalibratingEkf {
 public:
  static constexpr int kSize = kCalibratedStateSize;
  using Vector = Eigen::Matrix<double, kSize, 1>;
  using Matrix = Eigen::Matrix<double, kSize, kSize>;

  explicit CalibratingEkf(const EkfParams& params);

  // The pose part with its covariance; gains 1 and offset 0 with their priors.
  void reset(const State& x, const Covariance& P);
  // The whole state and covariance (e.g. a calibration carried over from an earlier flight).
  void reset(const Vector& z, const Matrix& P);

  // Eq. 3 on z: z <- z + f_z(z, u) dt; P <- A P A^T + B Q B^T + W dt, with Q on the six
  // measured inputs and W the gains' and offset's random walk.
  void predict(const Input& u_measured, double dt);

  // Eq. 4 for one measurement: a range (one with a circle()) is d + b, H = [dd/dx, 0, 1];
  // anything else sees the pose only. Joseph form.
  MeasurementUpdate update(const Measurement& z);

  const State& state() const { return x_; }
  const Covariance& covariance() const { return P_pose_; }
  // The calibration states [k_i, k_j, g_i, g_j, b] and the whole covariance.
  Eigen::Matrix<double, 5, 1> calibration() const { return z_.tail<5>(); }
  const Vector& full_state() const { return z_; }
  const Matrix& full_covariance() const { return P_; }
  const EkfParams& params() const { return params_; }

 private:
  void cache_pose();

  EkfParams params_;
  Eigen::Matrix<double, 6, 6> Q_;  // input noise covariance
  Vector walk_;                    // random-walk intensities (per second), zero on the pose
  Vector prior_;                   // prior variances of the calibration part
  Vector z_;
  Matrix P_;
  State x_;
  Covariance P_pose_;
};

}  // namespace obsloc
