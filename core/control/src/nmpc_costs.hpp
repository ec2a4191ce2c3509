// The residuals of the NMPC problem (nmpc_problem.hpp), one Ceres cost function with
// analytic Jacobians per cost or penalized constraint, named as the paper names them.
// Stage k has the position block p_k = [x, y] and the input block u_k = [v_i^x, v_i^y,
// v_j^x, v_j^y]. What changes every step (R(psi), J_C's reference and weight, 8f's box) the
// residuals read from the problem's NmpcStepData, which outlives them.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>
#include <ceres/sized_cost_function.h>

#include "nmpc_problem.hpp"

namespace obsloc {

// 8b as a penalty: sqrt(w) (p_{k+1} - p_k - f(p_k, psi, u_k) delta_t), f of eq. 1.
// Parameters: p_k, u_k, p_{k+1}.
class DynamicsConstraint final : public ceres::SizedCostFunction<2, 2, 4, 2> {
 public:
  DynamicsConstraint(const NmpcStepData& data, double dt, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const NmpcStepData& data_;
  double dt_, sqrt_w_;
};

// J_O (eq. 10): sqrt(w_O) a_O / (|f_O(x_k, u_k)| + eps_O), f_O of eq. 6. The absolute
// value: eq. 10 as printed, a_O / (f_O + eps_O), is singular where f_O = -eps_O and rewards
// negative f_O, yet det O < 0 is as observable as det O > 0.
// With `distance_power` k > 0, f_O / d^k takes the place of f_O. k = 3: det O of the range d
// itself (eq. 2) rather than of d^2 / 2 (eq. 6). k = 2: with the factored eq. 6,
// f_O / d^2 = 2 (v_i x R v_j) (p x v_rel) / d^2, the velocities' cross product times the
// bearing rate of p, which is what the tangential accuracy needs; f_O alone grows with d.
// Parameters: p_k, u_k.
class ObservabilityCost final : public ceres::SizedCostFunction<1, 2, 4> {
 public:
  ObservabilityCost(const NmpcStepData& data, double a_O, double eps_O, double w_O,
                    int distance_power = 0);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const NmpcStepData& data_;
  double a_O_, eps_O_, sqrt_w_;
  int power_;
};

// J_C (eq. 11): sqrt(w_C) (p_k - p~_k), the coordination (formation, tracking) cost.
// Parameters: p_k.
class CoordinationCost final : public ceres::SizedCostFunction<2, 2> {
 public:
  CoordinationCost(const NmpcStepData& data, int k);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const NmpcStepData& data_;
  int k_;
};

// J_U (eq. 12): sqrt(w_U) (u_k - u_{k-1}), the input smoothing cost, over an input of
// kInputs velocities (the pair's 4; a swarm's 2M). Parameters: u_{k-1}, u_k.
template <int kInputs>
class InputSmoothingCost final : public ceres::SizedCostFunction<kInputs, kInputs, kInputs> {
 public:
  explicit InputSmoothingCost(double w_U) : sqrt_w_(std::sqrt(w_U)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int i = 0; i < kInputs; ++i) r[i] = sqrt_w_ * (p[1][i] - p[0][i]);
    if (J == nullptr) return true;
    using RowMajor = Eigen::Matrix<double, kInputs, kInputs, Eigen::RowMajor>;
    if (J[0] != nullptr) Eigen::Map<RowMajor>{J[0]} = -sqrt_w_ * RowMajor::Identity();
    if (J[1] != nullptr) Eigen::Map<RowMajor>{J[1]} = sqrt_w_ * RowMajor::Identity();
    return true;
  }

 private:
  double sqrt_w_;
};

// The pair's J_U, on u_k = [v_i^x, v_i^y, v_j^x, v_j^y].
using SmoothingCost = InputSmoothingCost<4>;

// 8d as a penalty: sqrt(w) max(0, d - ||p_k||), d the planned safe distance. Parameters: p_k.
class SafeDistanceConstraint final : public ceres::SizedCostFunction<1, 2> {
 public:
  SafeDistanceConstraint(double d_safe, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double d_safe_, sqrt_w_;
};

// 8f as a penalty: sqrt(w) (p - hi)+ and sqrt(w) (p - lo)- on x and on y, [lo, hi] stage
// k's box (the box, widened while x_0 is outside it: NmpcProblem::set_step). Parameters: p_k.
class PositionBoundConstraint final : public ceres::SizedCostFunction<2, 2> {
 public:
  PositionBoundConstraint(const NmpcStepData& data, int k, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const NmpcStepData& data_;
  int k_;
  double sqrt_w_;
};

// All the residuals of stage k in one Ceres block, each still computed by its own cost
// function above: Ceres' work per Solve grows with the number of blocks, and one block per
// stage has the same Jacobian sparsity as four. Rows: 8b (2), then those of the parts in the
// order added; parameters p_k, u_k, p_{k+1}. A part reads p_k and u_k (kStateInput: J_O) or
// p_{k+1} (kNextState: J_C, 8d, 8f).
class StageCost final : public ceres::CostFunction {
 public:
  explicit StageCost(std::unique_ptr<DynamicsConstraint> dynamics);
  void add(std::unique_ptr<ceres::CostFunction> part, NmpcReads reads);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  struct Part {
    std::unique_ptr<ceres::CostFunction> cost;
    bool next_state;  // reads p_{k+1}, else p_k and u_k
    int row;
  };
  std::unique_ptr<DynamicsConstraint> dynamics_;
  std::vector<Part> parts_;
};

}  // namespace obsloc
