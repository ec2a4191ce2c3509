// Observability of the relative state from one range: the closed-form determinant f_O
// (paper eq. 6) and the Lie-derivative observability matrix O (eq. 5) of any measurement.
#pragma once

#include <Eigen/Core>
#include <ceres/jet.h>

#include "obsloc/model/jet_scalar.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/rotation.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// Eq. 6: f_O(x, u) = det O for h = (x^2 + y^2)/2, inputs held constant, yaw rates zero.
// Factored as f_O = 2 (v_i x R(psi) v_j) (p x v_rel) with v_rel = R(psi) v_j - v_i.
double f_O(const State& x, const PlanarInput& v);

// f_O and its gradient with respect to z = [x, y, psi, v_i^x, v_i^y, v_j^x, v_j^y].
double f_O(const State& x, const PlanarInput& v, Eigen::Matrix<double, 1, 7>* gradient);
// The same with R(psi) given (the NMPC's residuals: psi is fixed over a solve, so its
// rotation is computed once).
double f_O(double px, double py, const Rotation2d& R, const PlanarInput& v,
           Eigen::Matrix<double, 1, 7>* gradient);

// x as jets of its own scalar type with unit derivatives along each coordinate.
template <typename T>
Eigen::Matrix<ceres::Jet<T, 3>, 3, 1> seed(const Eigen::Matrix<T, 3, 1>& x) {
  Eigen::Matrix<ceres::Jet<T, 3>, 3, 1> xj;
  for (int i = 0; i < 3; ++i) {
    xj[i].a = x[i];
    xj[i].v[i] = constant<T>(1.0);
  }
  return xj;
}

// Eq. 5 building block: the K-th Lie derivative L_f^K h of a measurement function h along
// the relative dynamics f (eq. 1) with the input held constant. H is a functor
// `template <typename T> T operator()(const Eigen::Matrix<T, 3, 1>& x) const`.
// Gradients are taken with nested Ceres jets, so any smooth h works.
template <int K>
struct LieDerivative {
  template <typename T, typename H>
  static T eval(const H& h, const Eigen::Matrix<T, 3, 1>& x, const Input& u) {
    const Eigen::Matrix<ceres::Jet<T, 3>, 3, 1> xj = seed(x);
    const ceres::Jet<T, 3> previous = LieDerivative<K - 1>::eval(h, xj, u);  // L^{K-1} h and its gradient
    const Eigen::Matrix<T, 3, 1> f = relative_dynamics(x, u);
    T out = previous.v[0] * f[0];
    for (int i = 1; i < 3; ++i) out += previous.v[i] * f[i];
    return out;  // L^K h = grad(L^{K-1} h) . f
  }
};

template <>
struct LieDerivative<0> {
  template <typename T, typename H>
  static T eval(const H& h, const Eigen::Matrix<T, 3, 1>& x, const Input& /*u*/) {
    return h(x);
  }
};

// Gradient of L_f^K h at x.
template <int K, typename H>
Eigen::RowVector3d lie_derivative_gradient(const H& h, const State& x, const Input& u) {
  const ceres::Jet<double, 3> l = LieDerivative<K>::eval(h, seed(x), u);
  return l.v.transpose();
}

// Eq. 5: O = [grad L^0 h; grad L^1 h; grad L^2 h].
template <typename H>
Eigen::Matrix3d observability_matrix(const H& h, const State& x, const Input& u) {
  Eigen::Matrix3d o;
  o.row(0) = lie_derivative_gradient<0>(h, x, u);
  o.row(1) = lie_derivative_gradient<1>(h, x, u);
  o.row(2) = lie_derivative_gradient<2>(h, x, u);
  return o;
}

// Measurement functions for observability_matrix.
// h = (x^2 + y^2)/2: det O equals f_O exactly.
struct HalfSquaredRange {
  template <typename T>
  T operator()(const Eigen::Matrix<T, 3, 1>& x) const {
    return constant<T>(0.5) * (x[0] * x[0] + x[1] * x[1]);
  }
};

// h = d of eq. 2 with a height difference dh: det O = f_O / d^3.
struct Range {
  double dh = 0.0;
  template <typename T>
  T operator()(const Eigen::Matrix<T, 3, 1>& x) const {
    return range_model(x, dh);
  }
};

}  // namespace obsloc
