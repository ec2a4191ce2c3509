// Residuals and analytic Jacobians of the NMPC problem (8b, 8d, 8f, J_O eq. 10, J_C eq. 11, J_U eq. 12).
#include "nmpc_costs.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "obsloc/model/observability.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc {

using RowMajor2x2 = Eigen::Matrix<double, 2, 2, Eigen::RowMajor>;
using RowMajor2x4 = Eigen::Matrix<double, 2, 4, Eigen::RowMajor>;

DynamicsConstraint::DynamicsConstraint(const NmpcStepData& data, double dt, double weight)
    : data_(data), dt_(dt), sqrt_w_(std::sqrt(weight)) {}

bool DynamicsConstraint::Evaluate(double const* const* p, double* r, double** J) const {
  const Eigen::Map<const Eigen::Vector2d> pos(p[0]);
  const Eigen::Map<const Eigen::Vector4d> v(p[1]);
  const Eigen::Map<const Eigen::Vector2d> pos_next(p[2]);
  const Rotation2d& R = data_.R;
  const double c = R.cos(), s = R.sin();
  // Eq. 1 with zero yaw rates (psi constant).
  const Eigen::Vector2d f = relative_velocity(R, v[0], v[1], v[2], v[3]);
  Eigen::Map<Eigen::Vector2d>{r} = sqrt_w_ * (pos_next - pos - f * dt_);
  if (J == nullptr) return true;
  if (J[0] != nullptr) Eigen::Map<RowMajor2x2>{J[0]} = -sqrt_w_ * RowMajor2x2::Identity();
  if (J[1] != nullptr) {
    Eigen::Map<RowMajor2x4> j(J[1]);
    j << -1.0, 0.0, c, -s,
         0.0, -1.0, s, c;
    j *= -sqrt_w_ * dt_;
  }
  if (J[2] != nullptr) Eigen::Map<RowMajor2x2>{J[2]} = sqrt_w_ * RowMajor2x2::Identity();
  return true;
}

ObservabilityCost::ObservabilityCost(const NmpcStepData& data, double a_O, double eps_O,
                                     double w_O, int distance_power)
    : data_(data), a_O_(a_O), eps_O_(eps_O), sqrt_w_(std::sqrt(w_O)), power_(distance_power) {}

bool ObservabilityCost::Evaluate(double const* const* p, double* r, double** J) const {
  const Eigen::Map<const Eigen::Vector2d> x(p[0]);
  const PlanarInput v(p[1][0], p[1][1], p[1][2], p[1][3]);
  Eigen::Matrix<double, 1, 7> grad;
  double f = f_O(x[0], x[1], data_.R, v, J != nullptr ? &grad : nullptr);
  if (power_ > 0) {
    // g = f / d^k, grad g = grad f / d^k - k f / d^(k+2) [x, y, 0, ...].
    const double d2 = std::max(x[0] * x[0] + x[1] * x[1], 1e-12);
    const double dk = power_ == 2 ? d2 : std::pow(d2, 0.5 * power_);
    if (J != nullptr) {
      grad /= dk;
      grad[0] -= power_ * f * x[0] / (dk * d2);
      grad[1] -= power_ * f * x[1] / (dk * d2);
    }
    f /= dk;
  }
  const double denom = std::abs(f) + eps_O_;
  r[0] = sqrt_w_ * a_O_ / denom;
  if (J == nullptr) return true;
  const double sign = f > 0.0 ? 1.0 : (f < 0.0 ? -1.0 : 0.0);
  const Eigen::Matrix<double, 1, 7> dr = -sqrt_w_ * a_O_ * sign / (denom * denom) * grad;
  if (J[0] != nullptr) Eigen::Map<Eigen::RowVector2d>{J[0]} = dr.head<2>();
  if (J[1] != nullptr) Eigen::Map<Eigen::RowVector4d>{J[1]} = dr.tail<4>();
  return true;
}

CoordinationCost::CoordinationCost(const NmpcStepData& data, int k) : data_(data), k_(k) {}

bool CoordinationCost::Evaluate(double const* const* p, double* r, double** J) const {
  const double sqrt_w = data_.sqrt_w_C;
  const Eigen::Vector2d& reference = data_.reference[static_cast<std::size_t>(k_)];
  r[0] = sqrt_w * (p[0][0] - reference[0]);
  r[1] = sqrt_w * (p[0][1] - reference[1]);
  if (J != nullptr && J[0] != nullptr) {
    double* j = J[0];  // 2 x 2, row-major
    j[0] = sqrt_w; j[1] = 0.0;
    j[2] = 0.0; j[3] = sqrt_w;
  }
  return true;
}

PositionBoundConstraint::PositionBoundConstraint(const NmpcStepData& data, int k, double weight)
    : data_(data), k_(k), sqrt_w_(std::sqrt(weight)) {}

bool PositionBoundConstraint::Evaluate(double const* const* p, double* r, double** J) const {
  const Eigen::Vector2d& lower = data_.p_lower[static_cast<std::size_t>(k_)];
  const Eigen::Vector2d& upper = data_.p_upper[static_cast<std::size_t>(k_)];
  for (int i = 0; i < 2; ++i) {
    const double v = p[0][i], lo = lower[i], hi = upper[i];
    const double excess = v > hi ? v - hi : (v < lo ? v - lo : 0.0);
    r[i] = sqrt_w_ * excess;
    if (J != nullptr && J[0] != nullptr) {
      J[0][2 * i] = (i == 0 && excess != 0.0) ? sqrt_w_ : 0.0;
      J[0][2 * i + 1] = (i == 1 && excess != 0.0) ? sqrt_w_ : 0.0;
    }
  }
  return true;
}

SafeDistanceConstraint::SafeDistanceConstraint(double d_safe, double weight)
    : d_safe_(d_safe), sqrt_w_(std::sqrt(weight)) {}

bool SafeDistanceConstraint::Evaluate(double const* const* p, double* r, double** J) const {
  // Far outside the circle (nearly always) the penalty is zero without std::hypot: x^2 + y^2
  // is within a few ulps of d^2, far less than the 1e-4 margin, so no point inside is skipped.
  const double d2 = p[0][0] * p[0][0] + p[0][1] * p[0][1];
  if (d2 > 1.0001 * d_safe_ * d_safe_) {
    r[0] = 0.0;
    if (J != nullptr && J[0] != nullptr) J[0][0] = J[0][1] = 0.0;
    return true;
  }
  const double d = std::hypot(p[0][0], p[0][1]);
  const bool active = d < d_safe_;
  r[0] = active ? sqrt_w_ * (d_safe_ - d) : 0.0;
  if (J != nullptr && J[0] != nullptr) {
    const bool has_direction = active && d > 1e-12;
    J[0][0] = has_direction ? -sqrt_w_ * p[0][0] / d : 0.0;
    J[0][1] = has_direction ? -sqrt_w_ * p[0][1] / d : 0.0;
  }
  return true;
}

StageCost::StageCost(std::unique_ptr<DynamicsConstraint> dynamics) : dynamics_(std::move(dynamics)) {
  set_num_residuals(2);
  *mutable_parameter_block_sizes() = {2, 4, 2};
}

void StageCost::add(std::unique_ptr<ceres::CostFunction> part, NmpcReads reads) {
  if (reads != NmpcReads::kStateInput && reads != NmpcReads::kNextState) {
    throw std::invalid_argument("StageCost: a part reads p_k and u_k, or p_{k+1}");
  }
  const int row = num_residuals();
  set_num_residuals(row + part->num_residuals());
  parts_.push_back(Part{std::move(part), reads == NmpcReads::kNextState, row});
}

bool StageCost::Evaluate(double const* const* p, double* r, double** J) const {
  constexpr int kSizes[3] = {2, 4, 2};
  // 8b: all three blocks, rows 0..1, written in place (row-major, the same layout).
  if (!dynamics_->Evaluate(p, r, J)) return false;
  for (const Part& part : parts_) {
    const int m = part.cost->num_residuals();
    const bool next = part.next_state;
    const double* sub_params[2] = {next ? p[2] : p[0], p[1]};
    if (J == nullptr) {
      if (!part.cost->Evaluate(sub_params, r + part.row, nullptr)) return false;
      continue;
    }
    // A part's rows of a row-major block are contiguous in the stage's block with the same
    // column count, so the part writes its Jacobians in place; the blocks it does not read
    // get zero rows.
    double* sub_jac[2] = {nullptr, nullptr};
    bool want = false;
    for (int b = 0; b < 3; ++b) {
      if (J[b] == nullptr) continue;
      double* rows = J[b] + part.row * kSizes[b];
      // The part's own index of block b: p_k, u_k (kStateInput) or p_{k+1} (kNextState).
      const int i = next ? (b == 2 ? 0 : -1) : (b == 2 ? -1 : b);
      if (i < 0) {
        std::fill(rows, rows + m * kSizes[b], 0.0);
      } else {
        sub_jac[i] = rows;
        want = true;
      }
    }
    if (!part.cost->Evaluate(sub_params, r + part.row, want ? sub_jac : nullptr)) return false;
  }
  return true;
}

}  // namespace obsloc
