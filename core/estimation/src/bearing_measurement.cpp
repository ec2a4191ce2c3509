// The bearing measurement model and its Jacobian.
#include "obsloc/estimation/bearing_measurement.hpp"

#include <cmath>

#include "obsloc/model/angles.hpp"

namespace obsloc {

BearingMeasurement::BearingMeasurement(double bearing, double stddev, const Gate& gate)
    : Measurement(bearing, stddev * stddev, gate) {}

double BearingMeasurement::predict(const State& x) const { return std::atan2(x[1], x[0]); }

Eigen::RowVector3d BearingMeasurement::jacobian(const State& x) const {
  const double r2 = x[0] * x[0] + x[1] * x[1];
  if (!(r2 > 0.0)) return Eigen::RowVector3d::Zero();
  return Eigen::RowVector3d(-x[1] / r2, x[0] / r2, 0.0);
}

double BearingMeasurement::innovation(double predicted) const {
  return wrap_angle(value() - predicted);
}

}  // namespace obsloc
