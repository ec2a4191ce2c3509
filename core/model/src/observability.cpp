// Closed-form observability determinants f_O (eq. 6) of a pair and f_O^{kl} of two followers,
// and their analytic gradients.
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

State follower_pair_state(const State& x_0k, const State& x_0l) {
  const Eigen::Vector2d p = Rotation2d(x_0k[2]).unrotate(x_0l[0] - x_0k[0], x_0l[1] - x_0k[1]);
  return State(p[0], p[1], x_0l[2] - x_0k[2]);
}

double f_O_kl(const State& x_0k, const State& x_0l, const PlanarInput& v_kl) {
  return f_O_kl(x_0k, x_0l, v_kl, nullptr);
}

double f_O_kl(const State& x_0k, const State& x_0l, const PlanarInput& v_kl,
              Eigen::Matrix<double, 1, 10>* gradient) {
  return f_O_kl(x_0k.head<2>(), Rotation2d(x_0k[2]), x_0l.head<2>(), Rotation2d(x_0l[2]), v_kl,
                gradient);
}

double f_O_kl(const Eigen::Vector2d& p_0k, const Rotation2d& R_0k, const Eigen::Vector2d& p_0l,
              const Rotation2d& R_0l, const PlanarInput& v_kl,
              Eigen::Matrix<double, 1, 10>* gradient) {
  // In robot 0's frame: w_k, w_l the followers' velocities, dp = p_0l - p_0k their offset.
  const Eigen::Vector2d wk = R_0k.rotate(v_kl[0], v_kl[1]);
  const Eigen::Vector2d wl = R_0l.rotate(v_kl[2], v_kl[3]);
  const Eigen::Vector2d dp = p_0l - p_0k;
  const Eigen::Vector2d w_rel = wl - wk;  // eq. 1 of the pair k-l, turned into robot 0's frame
  // a = w_k x w_l (are the velocities parallel?), b = dp x w_rel (is the motion radial?).
  const double a = wk[0] * wl[1] - wk[1] * wl[0];
  const double b = dp[0] * w_rel[1] - dp[1] * w_rel[0];
  if (gradient != nullptr) {
    // d/dw of u x w' is [w'_y, -w'_x] for u and [-u_y, u_x] for w'; dw/dv = R,
    // dw/dpsi = [-w_y, w_x].
    const Eigen::RowVector2d da_dwk(wl[1], -wl[0]), da_dwl(-wk[1], wk[0]);
    const Eigen::RowVector2d db_ddp(w_rel[1], -w_rel[0]);
    const Eigen::RowVector2d db_dwl(-dp[1], dp[0]);
    const Eigen::RowVector2d db_dwk = -db_dwl;
    const Eigen::Vector2d dwk_dpsi(-wk[1], wk[0]), dwl_dpsi(-wl[1], wl[0]);
    Eigen::Matrix<double, 1, 10> da = Eigen::Matrix<double, 1, 10>::Zero();
    Eigen::Matrix<double, 1, 10> db = Eigen::Matrix<double, 1, 10>::Zero();
    da[2] = da_dwk.dot(dwk_dpsi);
    da[5] = da_dwl.dot(dwl_dpsi);
    da.segment<2>(6) = da_dwk * R_0k.matrix();
    da.segment<2>(8) = da_dwl * R_0l.matrix();
    db.segment<2>(0) = -db_ddp;
    db[2] = db_dwk.dot(dwk_dpsi);
    db.segment<2>(3) = db_ddp;
    db[5] = db_dwl.dot(dwl_dpsi);
    db.segment<2>(6) = db_dwk * R_0k.matrix();
    db.segment<2>(8) = db_dwl * R_0l.matrix();
    *gradient = 2.0 * (b * da + a * db);
  }
  return 2.0 * a * b;
}

}  // namespace obsloc
