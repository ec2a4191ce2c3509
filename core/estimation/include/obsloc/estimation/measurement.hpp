// A scalar measurement of the relative state as the EKF update (eq. 4) takes it: its value z,
// its model h(x) with the Jacobian H = dh/dx, its noise variance R and the gate on its NIS.
// The range of eq. 2 is one (range_measurement.hpp); a bearing, or a range to another robot,
// is another subclass fused by the same update.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "obsloc/model/types.hpp"

namespace obsloc {

// The Mahalanobis gate: a measurement whose NIS exceeds chi2 is rejected (when on).
struct Gate {
  bool on = false;
  double chi2 = 10.83;  // chi-square, 1 dof, p = 0.001
};

// A range circle: what a filter bank starts its hypotheses on (ekf_bank.hpp).
struct RangeCircle {
  double range = 0.0;  // m
  double dh = 0.0;     // m, h_j - h_i
};

class Measurement {
 public:
  virtual ~Measurement() = default;

  double value() const { return z_; }
  double variance() const { return R_; }
  const Gate& gate() const { return gate_; }

  // h(x), and H = dh/dx at x (zero: the measurement says nothing at x and is not fused).
  virtual double predict(const State& x) const = 0;
  virtual Eigen::RowVector3d jacobian(const State& x) const = 0;
  // z - h(x); an angle would wrap it.
  virtual double innovation(double predicted) const { return z_ - predicted; }
  // The circle this measurement puts robot j on, if it is a range from robot i.
  virtual std::optional<RangeCircle> circle() const { return std::nullopt; }

 protected:
  Measurement(double z, double variance, const Gate& gate) : z_(z), R_(variance), gate_(gate) {}

 private:
  double z_, R_;
  Gate gate_;
};

// Outcome of fusing one measurement.
struct MeasurementUpdate {
  bool used = false;        // the update was applied
  bool gated = false;       // rejected by the Mahalanobis gate
  double innovation = 0.0;  // z - h(x_prior)
  double innovation_variance = 0.0;  // S = H P H^T + R
  double nis = 0.0;         // innovation^2 / S
};

}  // namespace obsloc
