// The NMPC problem's terms and its per-step data (8c, R(psi), 8f, J_C).
#include "nmpc_problem.hpp"

#include <algorithm>
#include <cmath>

#include "obsloc/control/task.hpp"

namespace obsloc {

bool NmpcPlan::is_finite() const {
  for (const auto& xk : x)
    if (!xk.allFinite()) return false;
  for (const auto& uk : u)
    if (!uk.allFinite()) return false;
  return true;
}

NmpcProblem::NmpcProblem(const NmpcParams& params) : params_(params) {
  const auto n = static_cast<std::size_t>(params_.horizon);
  plan_.x.assign(n + 1, Eigen::Vector3d::Zero());
  plan_.u.assign(n, Eigen::Vector4d::Zero());
  data_.reference.assign(n + 1, Eigen::Vector2d::Zero());
  data_.p_lower.assign(n + 1, Eigen::Vector2d::Constant(params_.p_min));
  data_.p_upper.assign(n + 1, Eigen::Vector2d::Constant(params_.p_max));
  list_terms();
}

void NmpcProblem::list_terms() {
  using K = NmpcTermKind;
  using I = NmpcImposed;
  using R = NmpcReads;
  const NmpcParams& p = params_;
  terms_.clear();
  terms_.push_back({K::kDynamics, "8b dynamics", I::kPenalty, R::kStage});
  if (p.w_O > 0.0) terms_.push_back({K::kObservability, "J_O (eq. 10)", I::kPenalty, R::kStateInput});
  if (coordination_) terms_.push_back({K::kCoordination, "J_C (eq. 11)", I::kPenalty, R::kNextState});
  if (p.d_safe > 0.0 && p.d_safe_weight > 0.0) {
    terms_.push_back({K::kSafeDistance, "8d safe distance", I::kPenalty, R::kNextState});
  }
  terms_.push_back({K::kPositionBounds, "8f position bounds", I::kPenalty, R::kNextState});
  if (p.w_U > 0.0) terms_.push_back({K::kSmoothing, "J_U (eq. 12)", I::kPenalty, R::kInputPair});
  terms_.push_back({K::kInitialState, "8c initial state", I::kFixed, R::kFirstState});
  terms_.push_back({K::kInputBounds, "8e input bounds", I::kBounds, R::kInput});
}

double NmpcProblem::planned_safe_distance() const {
  const NmpcParams& p = params_;
  // 8d holds at the stage points; between two of them the relative position moves on a
  // chord of up to |v_rel|max delta_t, which dips inside the circle by at most its sagitta,
  // so the plan keeps that much more distance.
  const double half_chord =
      0.5 * p.dt * 2.0 * std::sqrt(2.0) * std::max(std::abs(p.v_min), std::abs(p.v_max));
  return p.d_safe + (half_chord < p.d_safe
                         ? p.d_safe - std::sqrt(p.d_safe * p.d_safe - half_chord * half_chord)
                         : p.d_safe);
}

bool NmpcProblem::set_step(const ControllerInput& in) {
  const NmpcParams& p = params_;
  const bool with_task = in.task != nullptr && in.task->active();
  const bool changed = with_task != coordination_;
  if (changed) {
    coordination_ = with_task;
    list_terms();
  }
  // 8c: the initial state is the estimate saturated to [x_l, x_u].
  Eigen::Vector3d& x0 = plan_.x[0];
  x0 = in.estimate.cwiseMax(p.x_lower).cwiseMin(p.x_upper);
  if (in.covariance.topLeftCorner<2, 2>().trace() < p.saturate_above_trace_P) {
    x0.head<2>() = in.estimate.head<2>();  // converged: no blind spot outside the box
  }
  data_.R = Rotation2d(x0[2]);  // constant over the horizon (zero yaw rates)
  // 8f: a plan from an x_0 outside the box cannot be inside it at once; the penalty would
  // then close a dynamics gap (8b) rather than fly back, and the pair would keep drifting
  // away. So stage k's box is the box widened to x_0 minus what robot i's own velocity
  // alone can win back in k stages; inside the box it is the box.
  const double back = std::min(std::abs(p.v_min), std::abs(p.v_max)) * p.dt;
  for (int k = 0; k <= p.horizon; ++k) {
    const Eigen::Array2d win = Eigen::Array2d::Constant(back * k);
    data_.p_upper[k] = (x0.head<2>().array() - win).max(p.p_max).matrix();
    data_.p_lower[k] = (x0.head<2>().array() + win).min(p.p_min).matrix();
  }
  if (with_task) {
    double w = in.task->weight();
    if (p.w_C_follows_trace_P) {
      // Remark 3: full weight once tr(P) <= 1 m^2, less while the estimate is uncertain.
      const double tr = in.covariance.trace();
      if (tr > 1.0) w /= tr;
    }
    data_.sqrt_w_C = std::sqrt(w);
    for (int k = 0; k <= p.horizon; ++k) data_.reference[k] = in.task->reference(in.t + k * p.dt);
  }
  return changed;
}

}  // namespace obsloc
