// What one NMPC solve reports (NmpcController::solve_at, last_report).
#pragma once

#include <string>

namespace obsloc {

struct NmpcSolveReport {
  int iterations = 0;        // Ceres iterations (successful and unsuccessful steps)
  double solve_ms = 0.0;     // wall time of ceres::Solve alone
  double cost = 0.0;         // J at the returned plan
  bool ok = false;           // a usable solution (Ceres' IsSolutionUsable) and a finite plan
  std::string termination;   // Ceres' termination type, or why the solve failed
  // Where Ceres spent the time (ms): preprocessing, residual and Jacobian evaluation,
  // the linear solver.
  double preprocessor_ms = 0.0, residual_ms = 0.0, jacobian_ms = 0.0, linear_solver_ms = 0.0;
};

}  // namespace obsloc
