// A bounded nonlinear least-squares problem laid out in stages, and its Levenberg-Marquardt
// solver: min 1/2 sum_i ||r_i(z)||^2 over z = (z_0, .., z_{S-1}), lower <= z <= upper, where
// every residual block reads variables of one stage or of two consecutive stages (and any
// constants). Its normal matrix J^T J is then block tridiagonal, S blocks of the stage size
// n, and one step costs O(S n^3) in a block Cholesky (block_tridiagonal.hpp) with nothing to
// analyse or order, where a general sparse solver orders and analyses the whole matrix at
// every solve.
//
// The iteration is Ceres' trust-region Levenberg-Marquardt as the NMPC configures it
// (nmpc_ceres.cpp: Jacobi scaling, the LM diagonal clamped to [1e-6, 1e32], Ceres' default
// tolerances and radius updates, the projected Armijo line search of
// nmpc.line_search_iterations on bounded problems), so both take the same steps up to
// rounding; the residuals are ceres::CostFunction as everywhere in the NMPC. The multiple
// shooting NMPC has this layout: stage k = the inputs u_k and the states x_{k+1} it leads to.
#pragma once

#include <memory>
#include <unordered_map>
#include <vector>

#include <ceres/cost_function.h>
#include <Eigen/Core>

#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/control/nmpc_solve_report.hpp"

namespace obsloc {

class StageLeastSquares {
 public:
  explicit StageLeastSquares(int stages);
  ~StageLeastSquares();
  StageLeastSquares(const StageLeastSquares&) = delete;
  StageLeastSquares& operator=(const StageLeastSquares&) = delete;

  // A block of `size` variables of stage `stage`, stored at `values` (read at solve, the
  // solution written back), each entry within [lower, upper] (+-inf: unbounded). Every
  // stage must end up with the same number of variables.
  void add_variable(int stage, double* values, int size, double lower, double upper);
  // A residual block on `blocks`: variables added before, or constants (any other pointer,
  // read at every evaluation). Throws std::invalid_argument if it reads stages further apart
  // than one or its blocks' sizes are not the cost's.
  void add_residual(std::unique_ptr<ceres::CostFunction> cost, const std::vector<double*>& blocks);

  // Levenberg-Marquardt from the values as they stand, with the NMPC's solver settings
  // (max_iterations, max_solve_ms, initial_trust_region_radius, line_search_iterations,
  // line_search_interpolation). ok: the solution usable (as Ceres' IsSolutionUsable) and finite.
  NmpcSolveReport solve(const NmpcParams& settings);
  // J = sum_i ||r_i||^2 at the values as they stand.
  double cost() const;

 private:
  struct Variable;
  struct Residual;
  class Workspace;

  void finish_layout();
  bool evaluate(const Eigen::VectorXd& z, double* cost, bool jacobians);

  int stages_;
  int stage_size_ = -1;
  std::vector<Variable> variables_;
  std::unordered_map<const double*, int> index_;  // a variable's values -> variables_
  std::vector<Residual> residuals_;
  std::unique_ptr<Workspace> work_;
};

}  // namespace obsloc
