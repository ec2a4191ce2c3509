// The swarm NMPC's residuals: the pair's, gathered from and scattered to the swarm's blocks;
// 8d between followers; J_O (eq. 10) of the follower pairs and its soft-minimum form.
#include "swarm_nmpc_costs.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "obsloc/model/observability.hpp"

namespace obsloc {
namespace {

constexpr int kMaxPairs = kMaxRobots * (kMaxRobots - 1) / 2;

// g = f_O / d^n of the pair a-b, f_O = f_O^{kl} of eq. 6 through robot 0's x_0a, x_0b
// (robot 0 itself: p = 0, R = I, where f_O^{kl} is the pair's f_O), d = ||p_b - p_a||, and
// its gradient over [p_a, p_b, v_a, v_b].
double observability_of_pair(const Eigen::Vector2d& p_a, const Rotation2d& R_a,
                             const Eigen::Vector2d& p_b, const Rotation2d& R_b,
                             const PlanarInput& v, int distance_power,
                             Eigen::Matrix<double, 1, 8>* gradient) {
  Eigen::Matrix<double, 1, 10> g10;
  double f = f_O_kl(p_a, R_a, p_b, R_b, v, gradient != nullptr ? &g10 : nullptr);
  Eigen::Matrix<double, 1, 8> grad;
  if (gradient != nullptr) grad << g10.segment<2>(0), g10.segment<2>(3), g10.segment<4>(6);
  if (distance_power > 0) {
    // g = f / d^n, grad g = grad f / d^n - n f / d^(n+2) d(d^2 / 2), as ObservabilityCost.
    const Eigen::Vector2d dp = p_b - p_a;
    const double d2 = std::max(dp.squaredNorm(), 1e-12);
    const double dn = distance_power == 2 ? d2 : std::pow(d2, 0.5 * distance_power);
    if (gradient != nullptr) {
      grad /= dn;
      const Eigen::RowVector2d radial = (distance_power * f / (dn * d2)) * dp.transpose();
      grad.segment<2>(0) += radial;
      grad.segment<2>(2) -= radial;
    }
    f /= dn;
  }
  if (gradient != nullptr) *gradient = grad;
  return f;
}

const Rotation2d& identity() {
  static const Rotation2d r(0.0);
  return r;
}

}  // namespace

FollowerStageCost::FollowerStageCost(std::unique_ptr<ceres::CostFunction> pair) : pair_(std::move(pair)) {
  const std::vector<int> sizes = {2, 4, 2};
  if (pair_->parameter_block_sizes() != sizes || pair_->num_residuals() > kMaxRows) {
    throw std::invalid_argument("FollowerStageCost: a pair stage of blocks {2, 4, 2}, at most 16 rows");
  }
  set_num_residuals(pair_->num_residuals());
  *mutable_parameter_block_sizes() = {2, 2, 2, 2};
}

bool FollowerStageCost::Evaluate(double const* const* p, double* r, double** J) const {
  const double gathered[4] = {p[1][0], p[1][1], p[2][0], p[2][1]};
  const double* blocks[3] = {p[0], gathered, p[3]};
  if (J == nullptr) return pair_->Evaluate(blocks, r, nullptr);
  const bool input = J[1] != nullptr || J[2] != nullptr;
  double input_jacobian[kMaxRows * 4];
  double* jacobians[3] = {J[0], input ? input_jacobian : nullptr, J[3]};
  if (!pair_->Evaluate(blocks, r, jacobians)) return false;
  for (int row = 0; row < num_residuals(); ++row) {
    const double* from = input_jacobian + 4 * row;  // d r_row / d[v_0, v_f], row-major
    if (J[1] != nullptr) std::copy(from, from + 2, J[1] + 2 * row);
    if (J[2] != nullptr) std::copy(from + 2, from + 4, J[2] + 2 * row);
  }
  return true;
}

FollowerSafeDistances::FollowerSafeDistances(int followers, const std::vector<double>& radius,
                                             double weight)
    : followers_(followers), radius_(radius), weight_(weight) {
  if (followers < 1) throw std::invalid_argument("FollowerSafeDistances: no followers");
  if (radius.size() != static_cast<std::size_t>(followers + followers * (followers - 1) / 2)) {
    throw std::invalid_argument("FollowerSafeDistances: one radius per pair of robots");
  }
  set_num_residuals(static_cast<int>(radius.size()));
  mutable_parameter_block_sizes()->assign(static_cast<std::size_t>(followers), 2);
}

bool FollowerSafeDistances::Evaluate(double const* const* p, double* r, double** J) const {
  const int rows = num_residuals();
  if (J != nullptr) {
    for (int b = 0; b < followers_; ++b) {
      if (J[b] != nullptr) std::fill(J[b], J[b] + 2 * rows, 0.0);
    }
  }
  int row = 0;
  for (int f = 0; f < followers_; ++f, ++row) {  // robot 0 and follower f
    const double* block[1] = {p[f]};
    const SafeDistanceConstraint pair(radius_[static_cast<std::size_t>(row)], weight_);
    double* jac[1] = {J != nullptr && J[f] != nullptr ? J[f] + 2 * row : nullptr};
    if (!pair.Evaluate(block, r + row, J != nullptr ? jac : nullptr)) return false;
  }
  for (int a = 0; a < followers_; ++a) {
    for (int b = a + 1; b < followers_; ++b, ++row) {
      const double diff[2] = {p[b][0] - p[a][0], p[b][1] - p[a][1]};
      const double* block[1] = {diff};
      double d_diff[2] = {0.0, 0.0};
      double* jac[1] = {d_diff};
      const SafeDistanceConstraint pair(radius_[static_cast<std::size_t>(row)], weight_);
      if (!pair.Evaluate(block, r + row, J != nullptr ? jac : nullptr)) return false;
      if (J == nullptr) continue;
      // d(p_g - p_f)/dp_g = I, /dp_f = -I.
      if (J[a] != nullptr) {
        J[a][2 * row] = -d_diff[0];
        J[a][2 * row + 1] = -d_diff[1];
      }
      if (J[b] != nullptr) {
        J[b][2 * row] = d_diff[0];
        J[b][2 * row + 1] = d_diff[1];
      }
    }
  }
  return true;
}

FollowerPairObservabilityCost::FollowerPairObservabilityCost(const NmpcStepData& k,
                                                             const NmpcStepData& l, double a_O,
                                                             double eps_O, double w_O,
                                                             int distance_power)
    : k_(k), l_(l), a_O_(a_O), eps_O_(eps_O), sqrt_w_(std::sqrt(w_O)), power_(distance_power) {}

bool FollowerPairObservabilityCost::Evaluate(double const* const* p, double* r, double** J) const {
  const Eigen::Vector2d p_k(p[0][0], p[0][1]), p_l(p[1][0], p[1][1]);
  const PlanarInput v(p[2][0], p[2][1], p[3][0], p[3][1]);
  Eigen::Matrix<double, 1, 8> grad;
  const double g = observability_of_pair(p_k, k_.R, p_l, l_.R, v, power_, J != nullptr ? &grad : nullptr);
  const double denom = std::abs(g) + eps_O_;
  r[0] = sqrt_w_ * a_O_ / denom;
  if (J == nullptr) return true;
  const double sign = g > 0.0 ? 1.0 : (g < 0.0 ? -1.0 : 0.0);
  const Eigen::Matrix<double, 1, 8> dr = -sqrt_w_ * a_O_ * sign / (denom * denom) * grad;
  for (int b = 0; b < 4; ++b) {
    if (J[b] != nullptr) Eigen::Map<Eigen::RowVector2d>{J[b]} = dr.segment<2>(2 * b);
  }
  return true;
}

SwarmObservabilitySoftMin::SwarmObservabilitySoftMin(std::vector<const NmpcStepData*> followers,
                                                     std::vector<RobotPair> pairs, double a_O,
                                                     double eps_O, double w_O, int distance_power,
                                                     double p)
    : followers_(std::move(followers)),
      pairs_(std::move(pairs)),
      a_O_(a_O),
      eps_O_(eps_O),
      sqrt_w_(std::sqrt(w_O)),
      power_(distance_power),
      p_(p) {
  const int n = static_cast<int>(followers_.size());
  if (n < 1 || pairs_.empty() || pairs_.size() > static_cast<std::size_t>(kMaxPairs) || !(p >= 1.0)) {
    throw std::invalid_argument("SwarmObservabilitySoftMin: followers, 1 to 28 pairs, p >= 1");
  }
  for (const RobotPair& q : pairs_) {
    if (q.a < 0 || q.a >= q.b || q.b > n) throw std::invalid_argument("SwarmObservabilitySoftMin: a pair a < b <= M - 1");
  }
  set_num_residuals(static_cast<int>(pairs_.size()));
  mutable_parameter_block_sizes()->assign(static_cast<std::size_t>(2 * n + 1), 2);
}

bool SwarmObservabilitySoftMin::Evaluate(double const* const* p, double* r, double** J) const {
  const int n = static_cast<int>(followers_.size());
  const double* const* v = p + n;  // v_0, .., v_{M-1}; p[f - 1] is p_f
  const std::size_t pairs = pairs_.size();
  std::array<double, kMaxPairs> c{};
  std::array<Eigen::Matrix<double, 1, 8>, kMaxPairs> dc;
  double largest = 0.0;
  for (std::size_t q = 0; q < pairs; ++q) {
    const int a = pairs_[q].a, b = pairs_[q].b;
    const Eigen::Vector2d p_a = a == 0 ? Eigen::Vector2d::Zero() : Eigen::Vector2d(p[a - 1][0], p[a - 1][1]);
    const Rotation2d& R_a = a == 0 ? identity() : followers_[static_cast<std::size_t>(a - 1)]->R;
    const Eigen::Vector2d p_b(p[b - 1][0], p[b - 1][1]);
    const Rotation2d& R_b = followers_[static_cast<std::size_t>(b - 1)]->R;
    const PlanarInput vq(v[a][0], v[a][1], v[b][0], v[b][1]);
    Eigen::Matrix<double, 1, 8> grad;
    const double g = observability_of_pair(p_a, R_a, p_b, R_b, vq, power_, J != nullptr ? &grad : nullptr);
    const double denom = std::abs(g) + eps_O_;
    c[q] = a_O_ / denom;  // eq. 10's term of pair q
    if (J != nullptr) {
      const double sign = g > 0.0 ? 1.0 : (g < 0.0 ? -1.0 : 0.0);
      dc[q] = -a_O_ * sign / (denom * denom) * grad;
    }
    largest = std::max(largest, c[q]);
  }
  // N = ||c||_2p, scaled by the largest term so that no power overflows.
  double sum = 0.0;
  for (std::size_t q = 0; largest > 0.0 && q < pairs; ++q) sum += std::pow(c[q] / largest, 2.0 * p_);
  const double norm = largest > 0.0 ? largest * std::pow(sum, 0.5 / p_) : 0.0;
  // r_q = sqrt(w_O) c_q (c_q / N)^(p - 1): sum_q r_q^2 = w_O N^2.
  std::array<double, kMaxPairs> ratio{};
  for (std::size_t q = 0; q < pairs; ++q) {
    ratio[q] = norm > 0.0 ? c[q] / norm : 0.0;
    r[q] = sqrt_w_ * c[q] * std::pow(ratio[q], p_ - 1.0);
  }
  if (J == nullptr) return true;
  const int blocks = 2 * n + 1;
  for (int blk = 0; blk < blocks; ++blk) {
    if (J[blk] != nullptr) std::fill(J[blk], J[blk] + 2 * pairs, 0.0);
  }
  if (norm == 0.0) return true;
  // Pair q's block entries: p_a (a > 0), p_b, v_a, v_b.
  auto block_of = [n](const RobotPair& q, int i) {
    return i == 0 ? q.a - 1 : (i == 1 ? q.b - 1 : (i == 2 ? n + q.a : n + q.b));
  };
  // dN/dz = sum_q (c_q / N)^(2p - 1) dc_q/dz, over every block (2 entries each).
  std::array<double, 2 * (2 * kMaxRobots - 1)> dN{};
  for (std::size_t q = 0; q < pairs; ++q) {
    const double w = std::pow(ratio[q], 2.0 * p_ - 1.0);
    for (int i = pairs_[q].a == 0 ? 1 : 0; i < 4; ++i) {
      const int blk = block_of(pairs_[q], i);
      dN[static_cast<std::size_t>(2 * blk)] += w * dc[q][2 * i];
      dN[static_cast<std::size_t>(2 * blk + 1)] += w * dc[q][2 * i + 1];
    }
  }
  // dr_q/dz = sqrt(w_O) (p (c_q / N)^(p - 1) dc_q/dz - (p - 1) (c_q / N)^p dN/dz).
  for (std::size_t q = 0; q < pairs; ++q) {
    const double own = sqrt_w_ * p_ * std::pow(ratio[q], p_ - 1.0);
    const double through_norm = p_ > 1.0 ? sqrt_w_ * (p_ - 1.0) * std::pow(ratio[q], p_) : 0.0;
    for (int blk = 0; through_norm != 0.0 && blk < blocks; ++blk) {
      if (J[blk] == nullptr) continue;
      J[blk][2 * q] = -through_norm * dN[static_cast<std::size_t>(2 * blk)];
      J[blk][2 * q + 1] = -through_norm * dN[static_cast<std::size_t>(2 * blk + 1)];
    }
    for (int i = pairs_[q].a == 0 ? 1 : 0; i < 4; ++i) {
      const int blk = block_of(pairs_[q], i);
      if (J[blk] == nullptr) continue;
      J[blk][2 * q] += own * dc[q][2 * i];
      J[blk][2 * q + 1] += own * dc[q][2 * i + 1];
    }
  }
  return true;
}

}  // namespace obsloc
