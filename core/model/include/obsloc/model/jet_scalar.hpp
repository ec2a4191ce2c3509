// Scalar helpers that work on doubles and on (nested) Ceres jets alike, for the model's
// templated equations.
#pragma once

#include <cmath>

#include <ceres/jet.h>

namespace obsloc {

// A constant of scalar type T: T itself for double, and for (nested) Ceres jets a jet with
// that value and zero derivatives. Ceres' jets take only their own scalar type, so
// constants must be lifted level by level when jets are nested (observability.hpp).
template <typename T>
struct ScalarConstant {
  static T make(double c) { return T(c); }
};
template <typename T, int N>
struct ScalarConstant<ceres::Jet<T, N>> {
  static ceres::Jet<T, N> make(double c) {
    ceres::Jet<T, N> j;  // default: zero derivatives
    j.a = ScalarConstant<T>::make(c);
    return j;
  }
};
template <typename T>
T constant(double c) {
  return ScalarConstant<T>::make(c);
}

// sqrt that also works on jets nested three deep (Ceres' own lifts double constants with
// T(1.0), which nested jets do not accept).
inline double nested_sqrt(double x) { return std::sqrt(x); }
template <typename T, int N>
ceres::Jet<T, N> nested_sqrt(const ceres::Jet<T, N>& f) {
  ceres::Jet<T, N> r;
  r.a = nested_sqrt(f.a);
  const T k = constant<T>(0.5) / r.a;  // d sqrt(a) = da / (2 sqrt(a))
  for (int i = 0; i < N; ++i) r.v[i] = f.v[i] * k;
  return r;
}

}  // namespace obsloc
