// The swarm's observability NMPC (issue "Swarm II"): one plan for all M robots, made at
// robot 0 on the swarm estimate, commanding every robot's velocity.
//
// Stage k has the input u_k = [v_0, v_1, .., v_{M-1}] (2M body velocities) and, per
// follower f, the position p_fk of its relative state x_0f (multiple shooting, as the pair's
// NMPC). J = J_O (eq. 10: by default the pair's term summed over the 0-f pairs; optionally
// also over the follower pairs k-l, and as a per-stage soft minimum over the pairs:
// nmpc.swarm_observability_*) + J_C (eq. 11, each follower its slot of a regular polygon
// around robot 0) + J_U (eq. 12, on all 2M inputs),
// under 8b and 8f per follower, 8c per follower, 8d between every two robots (0-f and f-g,
// each radius widened by the uncertainty of the estimates it is planned from), 8e on every
// input. Each follower's terms are the pair NMPC's own residuals on its pair
// input [v_0, v_f]; the pair controller (nmpc.hpp) stays what M = 2 runs.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "obsloc/control/controller.hpp"
#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/control/nmpc_solve_report.hpp"
#include "obsloc/model/swarm.hpp"

namespace obsloc {

class NmpcProblem;
class NmpcWarmStart;
class SwarmNmpcSolver;

// What the swarm controller knows when it plans: follower f's estimate at index f - 1.
struct SwarmControllerInput {
  std::int64_t step = 0;  // control step index
  double t = 0.0;         // s
  std::vector<State> estimates;         // x_0f, f = 1..M-1
  std::vector<Covariance> covariances;  // their 3x3 marginals
  const Task* task = nullptr;           // the pair's task, each follower's slot turned from it
};

class SwarmNmpcController {
 public:
  // robots: M in [3, kMaxRobots]; control_dt: the interval between calls (s).
  SwarmNmpcController(const NmpcParams& params, int robots, double control_dt);
  ~SwarmNmpcController();
  SwarmNmpcController(const SwarmNmpcController&) = delete;
  SwarmNmpcController& operator=(const SwarmNmpcController&) = delete;

  // Every robot's body velocity [v^x, v^y, 0] for the next step (u_0 of the plan, 8e-clipped);
  // a failed solve flies the moved previous plan (status.fallback). status.f_O: of the pairs
  // J_O covers (0-f, and k-l with swarm_observability_pairs: all), the f_O (eq. 6, estimate
  // and command) of the smallest magnitude; the violations: the largest over every follower
  // and pair.
  std::vector<BodyVelocity> command(const SwarmControllerInput& in, ControllerStatus& status);

  // The solve of command() without the fallback (benchmarks).
  NmpcSolveReport solve_at(const SwarmControllerInput& in, bool shift);
  const NmpcSolveReport& last_report() const { return last_report_; }

  int robots() const { return robots_; }
  // Follower f's planned states x_0..x_N (f = 1..M-1) and the swarm's inputs u_0..u_{N-1}.
  const std::vector<Eigen::Vector3d>& planned_states(int follower) const;
  const std::vector<Eigen::VectorXd>& planned_inputs() const { return u_; }
  // J_O of the plan (its form as nmpc.swarm_observability_*); each follower's pair view of
  // the inputs must be up to date (it is after command()).
  double plan_observability_cost() const;

  // Replaces the plan, made at control step `step` (benchmarks: a second controller solves
  // from another's warm start): x[f - 1] follower f's states x_0..x_N (f = 1..M-1), u the
  // swarm's inputs u_0..u_{N-1} (2M each); x_0 is overwritten by the next solve. Throws
  // std::invalid_argument for a plan of another shape or with a non-finite entry.
  void set_plan(const std::vector<std::vector<Eigen::Vector3d>>& x,
                const std::vector<Eigen::VectorXd>& u, std::int64_t step);

 private:
  Eigen::VectorXd safe_first_command(const SwarmControllerInput& in) const;
  void to_pair_inputs();    // u_ -> each follower's pair view [v_0, v_f]
  void from_pair_inputs();  // and back
  void widen_safe_radii(const SwarmControllerInput& in);
  void fall_back();
  void fill_violations(ControllerStatus& status) const;

  NmpcParams params_;
  int robots_;
  std::vector<std::unique_ptr<NmpcProblem>> problems_;       // one per follower: its stages, data
  std::vector<std::unique_ptr<NmpcWarmStart>> warm_starts_;  // the pair's warm start, per follower
  std::vector<Eigen::VectorXd> u_;                            // u_0..u_{N-1}, 2M each
  // 8d's planned radius of every pair (0-1, .., 0-(M-1), then 1-2, 1-3, .., 2-3, ..): the
  // pair's planned safe distance plus the margin of the estimates' uncertainty.
  std::vector<double> follower_radius_;
  std::unique_ptr<SwarmNmpcSolver> solver_;
  int failures_ = 0;
  NmpcSolveReport last_report_;
};

}  // namespace obsloc
