// The range measurement: eq. 2 and its Jacobian from the model.
#include "obsloc/estimation/range_measurement.hpp"

#include "obsloc/model/range_model.hpp"

namespace obsloc {

RangeMeasurement::RangeMeasurement(double range, double dh, double stddev, const Gate& gate)
    : Measurement(range, stddev * stddev, gate), dh_(dh) {}

double RangeMeasurement::predict(const State& x) const { return range_model(x, dh_); }

Eigen::RowVector3d RangeMeasurement::jacobian(const State& x) const {
  return range_jacobian(x, dh_);
}

RangeMeasurement range_measurement(double range, double dh, const EkfParams& ekf) {
  return RangeMeasurement(range, dh, ekf.range_std, Gate{ekf.gating, ekf.gate_chi2});
}

}  // namespace obsloc
