// The bearing of robot j seen from robot i, b = atan2(y_ij, x_ij) in i's frame (a camera or
// an antenna array): a second kind of measurement, fused by the same EKF update as the range.
#pragma once

#include "obsloc/estimation/measurement.hpp"

namespace obsloc {

class BearingMeasurement final : public Measurement {
 public:
  // bearing: the measured angle (rad); stddev: its noise (rad).
  BearingMeasurement(double bearing, double stddev, const Gate& gate = Gate{});

  double predict(const State& x) const override;  // atan2(y, x)
  // [-y, x, 0] / (x^2 + y^2); zero at the origin (no bearing there).
  Eigen::RowVector3d jacobian(const State& x) const override;
  // z - h wrapped to [-pi, pi): a bearing of 3.1 against a prediction of -3.1 is 0.08 off.
  double innovation(double predicted) const override;
};

}  // namespace obsloc
