// R(psi): a rotation of the plane, kept with its cosine and sine. obsloc's one rotation type:
// robot j's velocity in robot i's frame (eq. 1), body <-> world frames in the simulator, the
// NMPC's horizon heading. Templated on the scalar for Ceres jets (observability.hpp).
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace obsloc {

template <typename T>
class Rotation2 {
 public:
  using Vector2 = Eigen::Matrix<T, 2, 1>;

  explicit Rotation2(const T& angle) : cos_(cos_of(angle)), sin_(sin_of(angle)) {}

  const T& cos() const { return cos_; }
  const T& sin() const { return sin_; }

  // R v.
  Vector2 rotate(const T& x, const T& y) const {
    return Vector2(cos_ * x - sin_ * y, sin_ * x + cos_ * y);
  }
  // R^T v.
  Vector2 unrotate(const T& x, const T& y) const {
    return Vector2(cos_ * x + sin_ * y, -sin_ * x + cos_ * y);
  }
  // (dR/dpsi) v.
  Vector2 rotate_derivative(const T& x, const T& y) const {
    return Vector2(-sin_ * x - cos_ * y, cos_ * x - sin_ * y);
  }
  Eigen::Matrix<T, 2, 2> matrix() const {
    Eigen::Matrix<T, 2, 2> m;
    m << cos_, -sin_, sin_, cos_;
    return m;
  }

 private:
  static T cos_of(const T& a) {
    using std::cos;  // and ceres::cos for jets, by argument-dependent lookup
    return cos(a);
  }
  static T sin_of(const T& a) {
    using std::sin;
    return sin(a);
  }

  T cos_, sin_;
};

using Rotation2d = Rotation2<double>;

}  // namespace obsloc
