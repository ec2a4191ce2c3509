// The observability-maximizing NMPC (paper section 3): min J_O + J_C + J_U subject to
// 8b-8f over N stages, solved as one nonlinear least-squares problem with Ceres.
//
// Multiple shooting: every stage has a state block x_k and an input block u_k. The
// input bounds (8e) and the relative-position bounds (8f) are Ceres parameter bounds;
// the dynamics (8b) and the safe distance (8d) are weighted penalty residuals; the
// initial state (8c) is a constant block holding sat(x_hat). The Problem and all its
// blocks live as long as the controller: a step only rewrites values and solves.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "obsloc/control/controller.hpp"
#include "obsloc/model/rotation.hpp"
#include "obsloc/control/nmpc_params.hpp"

namespace ceres {
class Problem;
template <typename T>
class OrderedGroups;
}

namespace obsloc {

class NmpcController : public Controller {
 public:
  // control_dt: the interval between calls (s); the warm start shifts the plan by it.
  NmpcController(const NmpcParams& params, double control_dt);
  ~NmpcController() override;

  std::string name() const override { return "nmpc"; }
  Input command(const ControllerInput& in, ControllerStatus& status) override;

  // The current plan (after the last command): states x_0..x_N and inputs u_0..u_{N-1}.
  const std::vector<Eigen::Vector3d>& planned_states() const { return x_; }
  const std::vector<Eigen::Vector4d>& planned_inputs() const { return u_; }
  // J at the current plan for the current problem data (sum of squared residuals).
  double plan_cost() const;
  // J_O alone at the current plan.
  double plan_observability_cost() const;
  const NmpcParams& params() const { return params_; }

  // Per-call solver settings (benchmarks compare iteration caps on the same states).
  void set_max_iterations(int n) { params_.max_iterations = n; }

  struct SolveReport {
    int iterations = 0;        // Ceres iterations (successful and unsuccessful steps)
    double solve_ms = 0.0;     // wall time of ceres::Solve alone
    double cost = 0.0;         // J at the returned plan
    bool ok = false;           // finite plan, no solver failure
    std::string termination;   // Ceres' termination type, or why it failed
    // Where Ceres spent the time (ms): preprocessing, residual and Jacobian evaluation,
    // the linear solver.
    double preprocessor_ms = 0.0, residual_ms = 0.0, jacobian_ms = 0.0, linear_solver_ms = 0.0;
  };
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
  void build_problem(bool with_task);
  void initial_guess();
  int stages_elapsed(std::int64_t step) const;
  // Moves the plan to `step`; true if the states moved too (else they are to be rolled out).
  bool shift_plan(std::int64_t step, const Eigen::Vector3d& planned_x0);
  Eigen::Vector3d next_state(const Eigen::Vector3d& x, const Eigen::Vector4d& v) const;
  void roll_out();
  void prepare(const ControllerInput& in);
  SolveReport solve();
  bool plan_is_finite() const;
  void fill_violations(ControllerStatus& status) const;

  NmpcParams params_;
  double control_dt_;
  std::unique_ptr<ceres::Problem> problem_;
  std::vector<Eigen::Vector3d> x_;       // x_0 .. x_N; [x, y] of each is a parameter block
  Rotation2d psi_{0.0};                  // R(psi) of the horizon's relative yaw (residual data)
  std::int64_t last_step_ = -1;          // the step of the current plan
  std::vector<Eigen::Vector4d> u_;       // u_0 .. u_{N-1} (parameter blocks)
  std::vector<Eigen::Vector4d> shifted_; // the warm start: the fallback plan
  std::vector<Eigen::Vector2d> reference_;  // p~_k for J_C, k = 0..N
  std::vector<Eigen::Vector2d> p_lower_, p_upper_;  // 8f bounds of p_k, k = 0..N (residual data)
  double sqrt_w_C_ = 0.0;
  std::shared_ptr<ceres::OrderedGroups<double*>> ordering_;  // Ceres' linear_solver_ordering
  bool built_ = false;
  bool task_active_ = false;
  int failures_ = 0;
  SolveReport last_report_;
};

}  // namespace obsloc
