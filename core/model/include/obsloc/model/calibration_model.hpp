// The relative model of an uncalibrated pair: eq. 1 driven by the measured odometry times
// unknown gains, and eq. 2 read through an unknown range offset. The state
//   z = [x_ij, y_ij, psi_ij, k_i, k_j, g_i, g_j, b]
// holds the relative pose, each robot's speed gain k and yaw-rate gain g (true = gain x
// measured) and the range offset b (measured = d + b). The gains and the offset are
// constant in the model (a random walk in the filter: estimation/calibrating_ekf.hpp).
//
// Observability (tests/test_calibration.cpp, with the Lie-derivative code): z is locally
// observable from the range for generic motion. A range scale c (measured = c d + b) is not
// a state: with both robots at one height, c and a common factor on k_i, k_j are one
// direction the range cannot see (x, y, k_i, k_j times a and c / a give the same ranges),
// so c must be known (the `calibration:` section) and an unknown c ends up in the gains.
#pragma once

#include <Eigen/Core>

#include "obsloc/model/range_model.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

inline constexpr int kCalibratedStateSize = 8;
enum CalibrationStateIndex {
  kSpeedGainI = 3,
  kSpeedGainJ = 4,
  kYawRateGainI = 5,
  kYawRateGainJ = 6,
  kRangeOffset = 7
};

template <typename T>
using CalibratedState = Eigen::Matrix<T, kCalibratedStateSize, 1>;

// The true input from the measured one: [k_i v_i, g_i r_i, k_j v_j, g_j r_j].
template <typename T>
Eigen::Matrix<T, 6, 1> corrected_input(const CalibratedState<T>& z, const Input& u_measured) {
  Eigen::Matrix<T, 6, 1> u;
  u[kVix] = z[kSpeedGainI] * constant<T>(u_measured[kVix]);
  u[kViy] = z[kSpeedGainI] * constant<T>(u_measured[kViy]);
  u[kRi] = z[kYawRateGainI] * constant<T>(u_measured[kRi]);
  u[kVjx] = z[kSpeedGainJ] * constant<T>(u_measured[kVjx]);
  u[kVjy] = z[kSpeedGainJ] * constant<T>(u_measured[kVjy]);
  u[kRj] = z[kYawRateGainJ] * constant<T>(u_measured[kRj]);
  return u;
}

// dz/dt: eq. 1 on the corrected input; the gains and the offset do not move.
template <typename T>
CalibratedState<T> calibrated_dynamics(const CalibratedState<T>& z, const Input& u_measured) {
  CalibratedState<T> zdot;
  zdot.template head<3>() =
      relative_dynamics(Eigen::Matrix<T, 3, 1>(z.template head<3>()), corrected_input(z, u_measured));
  for (int i = 3; i < kCalibratedStateSize; ++i) zdot[i] = constant<T>(0.0);
  return zdot;
}

// Eq. 2 as an uncalibrated radio reports it: d + b (dh the height difference).
template <typename T>
T calibrated_range(const CalibratedState<T>& z, double dh) {
  return range_model(Eigen::Matrix<T, 3, 1>(z.template head<3>()), dh) + z[kRangeOffset];
}

}  // namespace obsloc
