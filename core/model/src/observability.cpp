// Closed-form observability determinant f_O (eq. 6) and its analytic gradient.
#include "obsloc/model/observability.hpp"

#include <cmath>

namespace obsloc {

double f_O(const State& x, const PlanarInput& v) { return f_O(x, v, nullptr); }

double f_O(const State& x, const PlanarInput& v, Eigen::Matrix<double, 1, 7>* gradient) {
  return f_O(x[0], x[1], Rotation2d(x[2]), v, gradient);
}

double f_O(double px, double py, const Rotation2d& R, const PlanarInput& v,
           Eigen::Matrix<double, 1, 7>* gradient) {
  const double vix = v[0], viy = v[1], vjx = v[2], vjy = v[3];
  const double c = R.cos(), s = R.sin();
  // w = R(psi) v_j: robot j's velocity in i's frame; v_rel = w - v_i (eq. 1).
  const Eigen::Vector2d w = R.rotate(vjx, vjy);
  const double wx = w[0], wy = w[1];
  const Eigen::Vector2d v_rel = relative_velocity(R, vix, viy, vjx, vjy);
  // a = v_i x w (are the velocities parallel?), b = p x v_rel (is the motion radial?).
  const double a = vix * wy - viy * wx;
  const double b = px * v_rel[1] - py * v_rel[0];
  if (gradient != nullptr) {
    // d/d[x, y, psi, vix, viy, vjx, vjy] of a and b; dw/dpsi = [-wy, wx].
    const Eigen::Matrix<double, 1, 7> da(0.0, 0.0, vix * wx + viy * wy, wy, -wx,
                                         vix * s - viy * c, vix * c + viy * s);
    const Eigen::Matrix<double, 1, 7> db(wy - viy, vix - wx, px * wx + py * wy, py,
                                         -px, px * s - py * c, px * c + py * s);
    *gradient = 2.0 * (b * da + a * db);
  }
  return 2.0 * a * b;
}

}  // namespace obsloc
