// The starting point of each solve: the previous plan moved to the current control step.
//
// The plan moves by the whole stages (delta_t) that elapsed since it was made, its last
// input held; between two moves (delta_t = 2 control steps: every other step) it is solved
// again as it stands. Its states move alike and are translated to start at the new x_0,
// their dynamics gaps (8b) kept; with `warm_start_states` "roll_out" they are rolled out
// from x_0 instead. The measurements behind this: docs/nmpc.md.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "nmpc_problem.hpp"
#include "obsloc/control/nmpc_params.hpp"

namespace obsloc {

class NmpcWarmStart {
 public:
  // control_dt: the interval between control steps (s).
  NmpcWarmStart(const NmpcParams& params, double control_dt);

  // The plan was made at control step `step` (by a solve, or handed in).
  void made_at(std::int64_t step) { last_step_ = step; }

  // Moves `plan` from the step it was made at to `step`: the inputs by the stages elapsed
  // (clipped to 8e), and, if the run continues and states are shifted, the states too,
  // translated so that the plan's state at that time lands on plan.x[0] (already the new
  // x_0; `planned_x0` is the old plan's). Returns true if the states moved (else they are
  // to be rolled out).
  bool move(NmpcPlan& plan, std::int64_t step, const Eigen::Vector3d& planned_x0);

  // The inputs as last moved, before a solve changed them: what the fallback flies.
  const std::vector<Eigen::Vector4d>& moved_inputs() const { return moved_; }

 private:
  int stages_elapsed(std::int64_t step) const;

  double v_min_, v_max_, dt_;
  int horizon_;
  bool shift_states_;
  double stages_per_step_;
  std::int64_t last_step_ = -1;  // the step the current plan was made at
  std::vector<Eigen::Vector4d> moved_;
};

// A non-degenerate first plan: u = 0 is a saddle of J_O (f_O and its gradient vanish), so
// the robots start on crossing velocities at half speed.
void cold_start(NmpcPlan& plan, double v_max);

// x + f(x, u) dt: 8b's stage map (eq. 1 with zero yaw rates, psi unchanged).
Eigen::Vector3d next_state(const Eigen::Vector3d& x, const Eigen::Vector4d& u, double dt);

// The states integrated from x_0 with the plan's inputs (every 8b gap closed).
void roll_out(NmpcPlan& plan, double dt);

// u clipped to 8e's [lo, hi] per component.
Eigen::Vector4d clip(const Eigen::Vector4d& u, double lo, double hi);

}  // namespace obsloc
