// Closed-form observability determinant f_O (eq. 6) and its analytic gradient.
#include "obsloc/model/observability.hpp"

#include <cmath>

namespace obsloc {

double f_O(const State& x, const PlanarInput& v) { return f_O(x, v, nullptr); }

double f_O(const State& x, const PlanarInput& v, Eigen::Matrix<double, 1, 7>* gradient) {
  return f_O(x[0], x[1], std::cos(x[2]), std::sin(x[2]), v, gradient);
}

double f_O(double px, double py, double c, double s, const PlanarInput& v,
           Eigen::Matrix<double, 1, 7>* gradient) {
  const double vix = v[0], viy = v[1], vjx = v[2], vjy = v[3];
  // w = R(psi) v_j: robot j's velocity in i's frame.
  const double wx = c * vjx - s * vjy;
  const double wy = s * vjx + c * vjy;
  // a = v_i x w (are the velocities parallel?), b = p x v_rel (is the motion radial?).
  const double a = vix * wy - viy * wx;
  const double b = px * (wy - viy) - py * (wx - vix);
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
