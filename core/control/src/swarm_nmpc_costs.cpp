// The swarm NMPC's residuals: the pair's, gathered from and scattered to the swarm's blocks.
#include "swarm_nmpc_costs.hpp"

#include <algorithm>
#include <stdexcept>

namespace obsloc {

FollowerStageCost::FollowerStageCost(std::unique_ptr<ceres::CostFunction> pair) : pair_(std::move(pair)) {
  const std::vector<int> sizes = {2, 4, 2};
  if (pair_->parameter_block_sizes() != sizes || pair_->num_residuals() > kMaxRows) {
    throw std::invalid_argument("FollowerStageCost: a pair stage of blocks {2, 4, 2}, at most 16 rows");
  }
  set_num_residuals(pair_->num_residuals());
  *mutable_parameter_block_sizes() = {2, 2, 2, 2};
}

bool FollowerStageCost::Evaluate(double const* const* p, double* r, double** J) const {
  const double pair_input[4] = {p[1][0], p[1][1], p[2][0], p[2][1]};
  const double* blocks[3] = {p[0], pair_input, p[3]};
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

}  // namespace obsloc
