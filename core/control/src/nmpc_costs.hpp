// The residuals of the NMPC's least-squares problem (paper eq. 8-12), as Ceres cost
// functions with analytic Jacobians. One stage k of the multiple-shooting horizon has
// the position block p_k = [x, y] and the input block u_k = [v_i^x, v_i^y, v_j^x, v_j^y].
// The relative yaw psi is no parameter: with zero yaw rates (eq. 1) it stays at its initial
// value over the horizon, so the residuals read it from storage the controller sets once
// per solve (350 -> 300 unknowns at N = 50, and a narrower band in the normal equations).
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>
#include <ceres/sized_cost_function.h>

#include "obsloc/model/rotation.hpp"

namespace obsloc {

// 8b: the gap of the forward-Euler dynamics, sqrt(w) (p_{k+1} - p_k - f(p_k, psi, u_k) dt).
// Parameters: p_k, u_k, p_{k+1}.
class DynamicsResidual final : public ceres::SizedCostFunction<2, 2, 4, 2> {
 public:
  DynamicsResidual(double dt, double weight, const Rotation2d* psi);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double dt_, sqrt_w_;
  const Rotation2d* psi_;
};

// J_O (eq. 10): sqrt(w_O) a_O / (|f_O(x_k, u_k)| + eps_O). The absolute value: eq. 10 as
// printed, a_O / (f_O + eps_O), is singular where f_O = -eps_O and rewards negative f_O,
// yet det O < 0 is as observable as det O > 0; |f_O| makes both signs equally good.
// Parameters: p_k, u_k.
// With `distance_power` k > 0, f_O / d^k takes the place of f_O. k = 3: det O of the range d
// itself (eq. 2) rather than of d^2 / 2 (eq. 6). k = 2: with the factored eq. 6,
// f_O / d^2 = 2 (v_i x R v_j) (p x v_rel) / d^2, the velocities' cross product times the
// bearing rate of p, which is what the tangential accuracy needs; f_O alone grows with d.
class ObservabilityResidual final : public ceres::SizedCostFunction<1, 2, 4> {
 public:
  ObservabilityResidual(double a_O, double eps_O, double w_O, const Rotation2d* psi,
                        int distance_power = 0);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double a_O_, eps_O_, sqrt_w_;
  const Rotation2d* psi_;
  int power_;
};

// J_C (eq. 11): sqrt(w_C) (p_k - p~_k). The reference and the weight are read from
// storage that the controller updates every step. Parameters: p_k.
class TrackingResidual final : public ceres::SizedCostFunction<2, 2> {
 public:
  TrackingResidual(const Eigen::Vector2d* reference, const double* sqrt_w_C);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const Eigen::Vector2d* reference_;
  const double* sqrt_w_;
};

// J_U (eq. 12): sqrt(w_U) (u_k - u_{k-1}). Parameters: u_{k-1}, u_k.
class SmoothingResidual final : public ceres::SizedCostFunction<4, 4, 4> {
 public:
  explicit SmoothingResidual(double w_U);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double sqrt_w_;
};

// A hinge penalty keeping the first kRows entries of one parameter block inside [lo, hi]:
// sqrt(w) (v - hi)+ and sqrt(w) (v - lo)- per entry.
template <int kRows, int kBlockSize>
class BoxPenaltyResidual final : public ceres::SizedCostFunction<kRows, kBlockSize> {
 public:
  BoxPenaltyResidual(double lo, double hi, double weight)
      : lo_(lo), hi_(hi), sqrt_w_(std::sqrt(weight)) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int i = 0; i < kRows; ++i) {
      const double v = p[0][i];
      const double excess = v > hi_ ? v - hi_ : (v < lo_ ? v - lo_ : 0.0);
      r[i] = sqrt_w_ * excess;
      if (J != nullptr && J[0] != nullptr) {
        for (int j = 0; j < kBlockSize; ++j) {
          J[0][kBlockSize * i + j] = (i == j && excess != 0.0) ? sqrt_w_ : 0.0;
        }
      }
    }
    return true;
  }

 private:
  double lo_, hi_, sqrt_w_;
};

// 8e as a penalty on u_k = [v_i^x, v_i^y, v_j^x, v_j^y]: [v_min, v_max] per component.
using InputBoundResidual = BoxPenaltyResidual<4, 4>;

// 8f as a penalty on p_k: sqrt(w) (p - hi)+ and sqrt(w) (p - lo)- on x and on y. The bounds
// are read from storage the controller sets every step: [p_min, p_max], widened while x_0 is
// outside the box to what the robots can win back by stage k (nmpc.cpp, prepare).
// Parameters: p_k.
class PositionBoundResidual final : public ceres::SizedCostFunction<2, 2> {
 public:
  PositionBoundResidual(const Eigen::Vector2d* lo, const Eigen::Vector2d* hi, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const Eigen::Vector2d* lo_;
  const Eigen::Vector2d* hi_;
  double sqrt_w_;
};

// 8d as a penalty: sqrt(w) max(0, d_safe - ||p_k||). Parameters: p_k.
class SafeDistanceResidual final : public ceres::SizedCostFunction<1, 2> {
 public:
  SafeDistanceResidual(double d_safe, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double d_safe_, sqrt_w_;
};

// All the residuals of one stage in one Ceres block, each still computed by its own functor
// above: Ceres' work per Solve grows with the number of blocks, and one block per stage
// has the same Jacobian sparsity as four. Rows: 8b (2), then those of the optional parts in
// the order given; parameters p_k, u_k, p_{k+1}. A part's `on` says which of the three it
// reads (p_k and u_k: J_O; p_{k+1}: J_C, 8d, 8f).
class StageCost final : public ceres::CostFunction {
 public:
  enum class On { kStateInput, kNextState };
  explicit StageCost(std::unique_ptr<DynamicsResidual> dynamics);
  void add(std::unique_ptr<ceres::CostFunction> part, On on);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  struct Part {
    std::unique_ptr<ceres::CostFunction> cost;
    On on;
    int row;
  };
  std::unique_ptr<DynamicsResidual> dynamics_;
  std::vector<Part> parts_;
};

}  // namespace obsloc
