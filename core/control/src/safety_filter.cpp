// The barrier rows (one per pair: n^T (R_a v_a - R_b v_b) <= rate (|p| - r), n = p / |p|),
// the box rows, and Hildreth's method: the projection of u onto their intersection by
// coordinate ascent on the dual, u' = u - A^T lambda, lambda >= 0.
#include "obsloc/control/safety_filter.hpp"

#include <algorithm>
#include <cmath>

namespace obsloc {

SafetyFilterResult filter_swarm_commands(const Eigen::VectorXd& u, const std::vector<double>& yaw,
                                         const std::vector<SafetyPair>& pairs, double rate,
                                         double v_min, double v_max, int sweeps) {
  const Eigen::Index n = u.size();
  struct Row {
    Eigen::VectorXd a;
    double b = 0.0, norm2 = 1.0, lambda = 0.0;
    bool barrier = false;
  };
  std::vector<Row> rows;
  if (rate > 0.0) {
    for (const SafetyPair& pair : pairs) {
      const double d = pair.p.norm();
      if (!std::isfinite(d) || d < 1e-9) continue;
      const Eigen::Vector2d dir = pair.p / d;
      Row row;
      row.a = Eigen::VectorXd::Zero(n);
      // d/dt p_ab = R_b v_b - R_a v_a in robot 0's frame (yaw rates zero).
      auto turned = [&](int r) {
        const double c = std::cos(yaw[static_cast<std::size_t>(r)]), s = std::sin(yaw[static_cast<std::size_t>(r)]);
        return Eigen::Vector2d(c * dir[0] + s * dir[1], -s * dir[0] + c * dir[1]);  // R_r^T n
      };
      row.a.segment<2>(2 * pair.a) = turned(pair.a);
      row.a.segment<2>(2 * pair.b) = -turned(pair.b);
      row.b = rate * (d - pair.radius);
      row.norm2 = row.a.squaredNorm();
      row.barrier = true;
      rows.push_back(std::move(row));
    }
  }
  for (Eigen::Index j = 0; j < n; ++j) {  // 8e: v_min <= u_j <= v_max
    Row upper, lower;
    upper.a = Eigen::VectorXd::Unit(n, j);
    upper.b = v_max;
    lower.a = -Eigen::VectorXd::Unit(n, j);
    lower.b = -v_min;
    rows.push_back(std::move(upper));
    rows.push_back(std::move(lower));
  }

  SafetyFilterResult out;
  out.u = u;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    double worst = 0.0;
    for (Row& row : rows) {
      const double g = row.a.dot(out.u) - row.b;  // > 0: violated
      const double step = std::max(-row.lambda, g / row.norm2);
      row.lambda += step;
      out.u -= step * row.a;
      worst = std::max(worst, g);
    }
    if (worst < 1e-9) break;
  }
  out.u = out.u.cwiseMax(v_min).cwiseMin(v_max);  // what is left of an infeasible box
  for (const Row& row : rows) {
    if (!row.barrier) continue;
    out.active += row.lambda > 0.0;
    out.max_residual = std::max(out.max_residual, row.a.dot(out.u) - row.b);
  }
  return out;
}

}  // namespace obsloc
