// Observability of the relative state from one range: the closed-form determinant f_O
// (paper eq. 6) and the Lie-derivative observability matrix O (eq. 5) of any measurement.
#pragma once

#include <array>
#include <vector>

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

// The relative state x_kl = [R(psi_0k)^T (p_0l - p_0k), psi_0l - psi_0k] of follower l in
// follower k's frame, from robot 0's relative states x_0k and x_0l (eq. 1 holds for it with
// the input [v_k, v_l]; yaw not wrapped).
State follower_pair_state(const State& x_0k, const State& x_0l);

// f_O^{kl}: eq. 6 for two followers k, l of robot 0, i.e. det O of their range
// h = ||p_0l - p_0k||^2 / 2 over their relative state, expressed through x_0k and x_0l with
// the followers' body velocities v_kl = [v_k^x, v_k^y, v_l^x, v_l^y] (robot 0's velocity
// cancels). Equal to f_O(follower_pair_state(x_0k, x_0l), v_kl); computed in robot 0's frame
// (cross products are rotation invariant): 2 (w_k x w_l) ((p_0l - p_0k) x (w_l - w_k)),
// w_k = R(psi_0k) v_k, w_l = R(psi_0l) v_l.
double f_O_kl(const State& x_0k, const State& x_0l, const PlanarInput& v_kl);
// f_O^{kl} and its gradient with respect to z = [x_0k (3), x_0l (3), v_k (2), v_l (2)].
double f_O_kl(const State& x_0k, const State& x_0l, const PlanarInput& v_kl,
              Eigen::Matrix<double, 1, 10>* gradient);
// The same with R(psi_0k), R(psi_0l) given (the swarm NMPC's residuals: the yaws are fixed
// over a solve); the gradient still has the 10 entries of z, the yaws' included.
double f_O_kl(const Eigen::Vector2d& p_0k, const Rotation2d& R_0k, const Eigen::Vector2d& p_0l,
              const Rotation2d& R_0l, const PlanarInput& v_kl,
              Eigen::Matrix<double, 1, 10>* gradient);

// x as jets of its own scalar type with unit derivatives along each coordinate.
template <typename T, int N>
Eigen::Matrix<ceres::Jet<T, N>, N, 1> seed(const Eigen::Matrix<T, N, 1>& x) {
  Eigen::Matrix<ceres::Jet<T, N>, N, 1> xj;
  for (int i = 0; i < N; ++i) {
    xj[i].a = x[i];
    xj[i].v[i] = constant<T>(1.0);
  }
  return xj;
}

// Eq. 1 as a functor of (state, input), for the Lie derivatives below.
struct RelativeDynamics {
  template <typename T>
  Eigen::Matrix<T, 3, 1> operator()(const Eigen::Matrix<T, 3, 1>& x, const Input& u) const {
    return relative_dynamics(x, u);
  }
};

// Mixed Lie derivatives L_{f(., u[K-1])} ... L_{f(., u[0])} h of a measurement function h
// along dynamics f of an N-dimensional state, the input held at u[0] for the first, u[1] for
// the second, ... (eq. 5's use one input for all). H is a functor
// `template <typename T> T operator()(const Eigen::Matrix<T, N, 1>& z) const`, F one
// `template <typename T> Eigen::Matrix<T, N, 1> operator()(const Eigen::Matrix<T, N, 1>& z,
// const Input& u) const`. Gradients are taken with nested Ceres jets, so any smooth h, f work.
template <int K>
struct MixedLieDerivative {
  template <typename T, int N, typename H, typename F>
  static T eval(const H& h, const F& f, const Eigen::Matrix<T, N, 1>& z, const Input* u) {
    // L^{K-1} h and its gradient
    const ceres::Jet<T, N> previous = MixedLieDerivative<K - 1>::eval(h, f, seed(z), u);
    const Eigen::Matrix<T, N, 1> fz = f(z, u[K - 1]);
    T out = previous.v[0] * fz[0];
    for (int i = 1; i < N; ++i) out += previous.v[i] * fz[i];
    return out;  // L^K h = grad(L^{K-1} h) . f(., u[K-1])
  }
};

template <>
struct MixedLieDerivative<0> {
  template <typename T, int N, typename H, typename F>
  static T eval(const H& h, const F& /*f*/, const Eigen::Matrix<T, N, 1>& z, const Input* /*u*/) {
    return h(z);
  }
};

// Eq. 5 building block: the K-th Lie derivative L_f^K h along eq. 1 with the input held
// constant.
template <int K>
struct LieDerivative {
  template <typename T, typename H>
  static T eval(const H& h, const Eigen::Matrix<T, 3, 1>& x, const Input& u) {
    std::array<Input, K> inputs;
    inputs.fill(u);
    return MixedLieDerivative<K>::eval(h, RelativeDynamics{}, x, inputs.data());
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

// The observability codistribution of (f, h) at z up to second order, for a state whose
// parameters only show under changing inputs: the gradients of h, of L_a h and of L_b L_a h
// for every input a, b of `inputs` (1 + n + n^2 rows). Its rank is the number of directions
// of z the measurement sees locally; a rank below N names an unobservable combination.
template <int N, typename H, typename F>
Eigen::Matrix<double, Eigen::Dynamic, N> observability_codistribution(
    const H& h, const F& f, const Eigen::Matrix<double, N, 1>& z, const std::vector<Input>& inputs) {
  const auto n = static_cast<int>(inputs.size());
  Eigen::Matrix<double, Eigen::Dynamic, N> rows(1 + n + n * n, N);
  const auto zj = seed(z);
  rows.row(0) = MixedLieDerivative<0>::eval(h, f, zj, inputs.data()).v.transpose();
  for (int a = 0; a < n; ++a) {
    const Input first[1] = {inputs[a]};
    rows.row(1 + a) = MixedLieDerivative<1>::eval(h, f, zj, first).v.transpose();
    for (int b = 0; b < n; ++b) {
      const Input both[2] = {inputs[a], inputs[b]};
      rows.row(1 + n + a * n + b) = MixedLieDerivative<2>::eval(h, f, zj, both).v.transpose();
    }
  }
  return rows;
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
