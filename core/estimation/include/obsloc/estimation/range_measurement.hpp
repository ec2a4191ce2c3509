// The UWB range between the two robots (paper eq. 2) as a measurement the EKF fuses.
#pragma once

#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/measurement.hpp"

namespace obsloc {

class RangeMeasurement final : public Measurement {
 public:
  // range: the measured d (m); dh = h_j - h_i (m); stddev: the range noise (m).
  RangeMeasurement(double range, double dh, double stddev, const Gate& gate = Gate{});

  double predict(const State& x) const override;
  Eigen::RowVector3d jacobian(const State& x) const override;
  std::optional<RangeCircle> circle() const override { return RangeCircle{value(), dh_}; }
  double dh() const { return dh_; }

 private:
  double dh_;
};

// A range with the filter's configured noise and gate (ekf.range_std, ekf.gating, ekf.gate_chi2).
RangeMeasurement range_measurement(double range, double dh, const EkfParams& ekf);

}  // namespace obsloc
