// What the observability NMPC solves (paper section 3), with no solver in it: the horizon's
// stages, the data its residuals read, and its costs and constraints with their equation
// numbers. The Ceres back end (nmpc_ceres.hpp) builds its problem from this.
//
//   min  J_O (eq. 10) + J_C (eq. 11) + J_U (eq. 12)  over p_1..p_N, u_0..u_{N-1}
//   s.t. 8b dynamics, 8c initial state, 8d safe distance, 8e input bounds, 8f position bounds
//
// Multiple shooting over N stages of delta_t: stage k has the relative position
// p_k = [x_k, y_k] and the input u_k = [v_i^x, v_i^y, v_j^x, v_j^y]. The relative yaw is no
// unknown: eq. 1 has no yaw rates, so it keeps x_0's value over the horizon and is data
// (R(psi) in NmpcStepData).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "obsloc/control/controller.hpp"
#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/model/rotation.hpp"

namespace obsloc {

// The terms of the problem; each has one implementation.
enum class NmpcTermKind {
  kDynamics,        // 8b: x_{k+1} = x_k + f(x_k, u_k) delta_t, f of eq. 1
  kObservability,   // J_O, eq. 10
  kCoordination,    // J_C, eq. 11
  kSafeDistance,    // 8d: ||p_k|| >= d_safe
  kPositionBounds,  // 8f: p_min <= x_k, y_k <= p_max
  kSmoothing,       // J_U, eq. 12
  kInitialState,    // 8c: x_0 = sat(x_hat)
  kInputBounds,     // 8e: v_min <= u_k <= v_max
};

// How a term is imposed.
enum class NmpcImposed {
  kPenalty,  // a weighted least-squares residual: a cost, or a constraint as a stiff penalty
  kFixed,    // the block it names is held at its value
  kBounds,   // box bounds on the unknowns
};

// The blocks of stage k that a term reads.
enum class NmpcReads {
  kStage,       // p_k, u_k, p_{k+1}
  kStateInput,  // p_k, u_k
  kNextState,   // p_{k+1}
  kInputPair,   // u_{k-1}, u_k (stages k >= 1)
  kFirstState,  // p_0
  kInput,       // u_k
};

struct NmpcTerm {
  NmpcTermKind kind;
  const char* label;  // the paper's name and equation, e.g. "J_O (eq. 10)"
  NmpcImposed imposed;
  NmpcReads reads;
};

// The values over the horizon: the unknowns and the fixed start.
struct NmpcPlan {
  // x_0..x_N = [x, y, psi]. [x, y] of x_1..x_N are unknowns; x_0 is 8c's sat(x_hat), held.
  std::vector<Eigen::Vector3d> x;
  std::vector<Eigen::Vector4d> u;  // u_0..u_{N-1}, unknowns

  bool is_finite() const;
};

// What the residuals read besides the plan, rewritten every control step.
struct NmpcStepData {
  Rotation2d R{0.0};                              // R(psi) of x_0, constant over the horizon
  double sqrt_w_C = 0.0;                          // J_C: sqrt(w_C) of this step
  std::vector<Eigen::Vector2d> reference;         // J_C: p~_k, k = 0..N
  std::vector<Eigen::Vector2d> p_lower, p_upper;  // 8f: the box of p_k, k = 0..N
};

class NmpcProblem {
 public:
  explicit NmpcProblem(const NmpcParams& params);

  const NmpcParams& params() const { return params_; }
  int horizon() const { return params_.horizon; }  // N
  double dt() const { return params_.dt; }         // delta_t

  // The terms present, in the order of the residuals: those of stage k (8b first), then
  // J_U, then the fixed block and the bounds. J_O, 8d and J_U only with a weight > 0, J_C
  // only while a task is active.
  const std::vector<NmpcTerm>& terms() const { return terms_; }

  // 8c, R(psi), 8f and J_C for this control step. Returns true if the terms changed (a task
  // became active or inactive), after which a back end must rebuild.
  bool set_step(const ControllerInput& in);

  // 8d's radius at the stage points: d_safe plus the most a chord between two of them dips
  // inside the circle.
  double planned_safe_distance() const;

  NmpcPlan& plan() { return plan_; }
  const NmpcPlan& plan() const { return plan_; }
  const NmpcStepData& data() const { return data_; }

 private:
  void list_terms();

  NmpcParams params_;
  NmpcPlan plan_;
  NmpcStepData data_;
  bool coordination_ = false;  // J_C present
  std::vector<NmpcTerm> terms_;
};

}  // namespace obsloc
