// A known calibration of the pair's sensors (the `calibration:` section of default.yaml),
// found offline, applied to every measurement before the estimator sees it: the inverse of
// the uncalibrated sensor model of the fault injection (sim/faults.hpp),
//   measured speed = speed / speed_gain,   measured yaw rate = yaw rate / yaw_rate_gain,
//   measured range = range_scale * d + range_offset.
// The identity (all gains and the scale 1, the offset 0) changes nothing, bit for bit.
#pragma once

#include "obsloc/config/defaults.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

struct SensorCalibration {
  double speed_gain_i = defaults::calibration::speed_gain_i;  // true = gain x measured
  double speed_gain_j = defaults::calibration::speed_gain_j;
  double yaw_rate_gain_i = defaults::calibration::yaw_rate_gain_i;
  double yaw_rate_gain_j = defaults::calibration::yaw_rate_gain_j;
  double range_scale = defaults::calibration::range_scale;    // measured = scale d + offset
  double range_offset = defaults::calibration::range_offset;  // m

  bool identity() const;
  // The inputs the robots flew, from the measured ones.
  Input corrected(const Input& u_measured) const;
  // The range of eq. 2, from the measured one (not below 0).
  double corrected_range(double measured) const;
};

}  // namespace obsloc
