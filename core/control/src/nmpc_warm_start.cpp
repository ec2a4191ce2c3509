// The warm start: the previous plan moved by whole stages, its states translated or rolled out.
#include "nmpc_warm_start.hpp"

#include <algorithm>
#include <cmath>

#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/rotation.hpp"

namespace obsloc {

Eigen::Vector4d clip(const Eigen::Vector4d& u, double lo, double hi) {
  return u.cwiseMax(lo).cwiseMin(hi);
}

void cold_start(NmpcPlan& plan, double v_max) {
  const double v = 0.5 * v_max;
  for (auto& u : plan.u) u = Eigen::Vector4d(v, 0.0, 0.0, v);
}

Eigen::Vector3d next_state(const Eigen::Vector3d& x, const Eigen::Vector4d& u, double dt) {
  const Eigen::Vector2d f = relative_velocity(Rotation2d(x[2]), u[0], u[1], u[2], u[3]);
  Eigen::Vector3d next = x;
  next[0] += dt * f[0];
  next[1] += dt * f[1];
  return next;
}

void roll_out(NmpcPlan& plan, double dt) {
  for (std::size_t k = 0; k < plan.u.size(); ++k) plan.x[k + 1] = next_state(plan.x[k], plan.u[k], dt);
}

NmpcWarmStart::NmpcWarmStart(const NmpcParams& params, double control_dt)
    : v_min_(params.v_min),
      v_max_(params.v_max),
      dt_(params.dt),
      horizon_(params.horizon),
      shift_states_(params.warm_start_states == "shift"),
      stages_per_step_(control_dt / params.dt),
      moved_(static_cast<std::size_t>(params.horizon), Eigen::Vector4d::Zero()) {}

int NmpcWarmStart::stages_elapsed(std::int64_t step) const {
  return static_cast<int>(std::floor(static_cast<double>(step) * stages_per_step_ + 1e-9));
}

bool NmpcWarmStart::move(NmpcPlan& plan, std::int64_t step, const Eigen::Vector3d& planned_x0) {
  const int n = horizon_;
  auto& x = plan.x;
  auto& u = plan.u;
  // Steps may be skipped (a live controller missing an estimate) or restart (a new run).
  const bool continues = last_step_ >= 0 && step > last_step_;
  const int m = std::clamp(continues ? stages_elapsed(step) - stages_elapsed(last_step_) : 0, 0, n);
  for (int k = 0; k < n; ++k) moved_[k] = u[std::min(n - 1, k + m)];  // the last one held
  for (int k = 0; k < n; ++k) u[k] = clip(moved_[k], v_min_, v_max_);
  if (!continues || !shift_states_) return false;
  // The states move with the inputs and are translated to start at the new x_0 (8b does
  // not depend on the position, so every gap is kept and the first one is the old plan's
  // gap at that stage); the m new ones at the end follow the held input.
  const Eigen::Vector2d delta = x[0].head<2>() - (m == 0 ? planned_x0 : x[m]).head<2>();
  for (int k = 1; k + m <= n; ++k) x[k] = x[k + m];
  const double psi = x[0][2];
  for (int k = 1; k <= n - m; ++k) {
    x[k].head<2>() += delta;
    x[k][2] = psi;
  }
  for (int k = std::max(1, n - m + 1); k <= n; ++k) x[k] = next_state(x[k - 1], u[k - 1], dt_);
  return true;
}

}  // namespace obsloc
