// The known calibration: the uncalibrated sensor model, inverted.
#include "obsloc/estimation/sensor_calibration.hpp"

#include <algorithm>

namespace obsloc {

bool SensorCalibration::identity() const {
  return speed_gain_i == 1.0 && speed_gain_j == 1.0 && yaw_rate_gain_i == 1.0 &&
         yaw_rate_gain_j == 1.0 && range_scale == 1.0 && range_offset == 0.0;
}

Input SensorCalibration::corrected(const Input& u) const {
  Input out = u;
  out[kVix] *= speed_gain_i;
  out[kViy] *= speed_gain_i;
  out[kRi] *= yaw_rate_gain_i;
  out[kVjx] *= speed_gain_j;
  out[kVjy] *= speed_gain_j;
  out[kRj] *= yaw_rate_gain_j;
  return out;
}

double SensorCalibration::corrected_range(double measured) const {
  return std::max(0.0, (measured - range_offset) / range_scale);
}

}  // namespace obsloc
