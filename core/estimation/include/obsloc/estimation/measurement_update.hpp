// Eq. 4 for one scalar measurement on a filter of any dimension N: the innovation and its
// gate, then the gain and the Joseph-form covariance update. Shared by RelativeEkf (N = 3),
// BiasAugmentedEkf (N = 6), which differ only in what the gain's rows correct, and the joint
// swarm filter (N = Eigen::Dynamic, 3 per follower).
#pragma once

#include <Eigen/Core>

#include "obsloc/estimation/measurement.hpp"

namespace obsloc {

// The innovation z - h, its variance S = H P H^T + R and NIS, and whether the gate (if on)
// rejects it: `gated` set, `used` not yet.
template <int N>
MeasurementUpdate gated_innovation(const Measurement& z, const Eigen::Matrix<double, 1, N>& H,
                                   const Eigen::Matrix<double, N, N>& P, double predicted) {
  MeasurementUpdate out;
  out.innovation = z.innovation(predicted);
  const double S = (H * P * H.transpose())(0, 0) + z.variance();
  out.innovation_variance = S;
  out.nis = out.innovation * out.innovation / S;
  out.gated = z.gate().on && out.nis > z.gate().chi2;
  return out;
}

// The gain K = P H^T / S, and P <- (I - K H) P (I - K H)^T + R K K^T (Joseph form keeps P
// symmetric positive definite under round-off). Returns K.
template <int N>
Eigen::Matrix<double, N, 1> joseph_update(const Eigen::Matrix<double, 1, N>& H, double S,
                                          double R, Eigen::Matrix<double, N, N>& P) {
  using MatrixN = Eigen::Matrix<double, N, N>;
  const Eigen::Matrix<double, N, 1> K = P * H.transpose() / S;
  const MatrixN IKH = MatrixN::Identity(P.rows(), P.cols()) - K * H;
  P = IKH * P * IKH.transpose() + R * K * K.transpose();
  P = (0.5 * (P + P.transpose())).eval();  // eval: no aliasing
  return K;
}

}  // namespace obsloc
