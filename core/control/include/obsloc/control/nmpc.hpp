// The observability-maximizing NMPC (paper section 3): min J_O + J_C + J_U subject to
// 8b-8f over N stages, solved as one nonlinear least-squares problem with Ceres.
//
// Multiple shooting: every stage has a position block p_k and an input block u_k. The
// initial state (8c) is a constant block holding sat(x_hat); the input bounds (8e) are
// Ceres parameter bounds; the dynamics (8b), the safe distance (8d) and the position box
// (8f) are stiff penalty residuals. In parts (core/control/src): the problem description
// (nmpc_problem), the warm start (nmpc_warm_start), the residuals (nmpc_costs), the Ceres
// back end (nmpc_ceres); this controller ties them and adds the fallback and diagnostics.
// The Ceres problem lives as long as its terms do: a step only rewrites values and solves.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "obsloc/control/controller.hpp"
#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/control/nmpc_solve_report.hpp"

namespace obsloc {

class NmpcProblem;
class NmpcWarmStart;
class NmpcCeresSolver;

class NmpcController : public Controller {
 public:
  // control_dt: the interval between calls (s); the warm start shifts the plan by it.
  NmpcController(const NmpcParams& params, double control_dt);
  ~NmpcController() override;

  std::string name() const override { return "nmpc"; }
  Input command(const ControllerInput& in, ControllerStatus& status) override;

  // The current plan (after the last command): states x_0..x_N and inputs u_0..u_{N-1}.
  const std::vector<Eigen::Vector3d>& planned_states() const;
  const std::vector<Eigen::Vector4d>& planned_inputs() const;
  // J at the current plan for the current problem data (sum of squared residuals).
  double plan_cost() const;
  // J_O alone at the current plan.
  double plan_observability_cost() const;
  const NmpcParams& params() const { return params_; }

  // Per-call solver settings (benchmarks compare iteration caps on the same states).
  void set_max_iterations(int n) { params_.max_iterations = n; }

  using SolveReport = NmpcSolveReport;
  const SolveReport& last_report() const { return last_report_; }
  // Replaces the plan (x_0..x_N, u_0..u_{N-1}), made at control step `step`; x_0 is
  // overwritten by the next solve.
  void set_plan(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector4d>& u,
                std::int64_t step);
  // Solves from the current plan (moved first if `shift`) with x_0 = sat(in.estimate),
  // without the fallback: command() is this plus the fallback; benchmarks call it to compare
  // solver settings on the same warm start.
  SolveReport solve_at(const ControllerInput& in, bool shift);

 private:
  void fall_back();
  void fill_violations(ControllerStatus& status) const;

  NmpcParams params_;  // the solver settings are read at every solve
  std::unique_ptr<NmpcProblem> problem_;        // what is solved, the plan and the step data
  std::unique_ptr<NmpcWarmStart> warm_start_;   // moves the plan from step to step
  std::unique_ptr<NmpcCeresSolver> solver_;     // built on the first solve, again when J_C comes or goes
  int failures_ = 0;
  SolveReport last_report_;
};

}  // namespace obsloc
