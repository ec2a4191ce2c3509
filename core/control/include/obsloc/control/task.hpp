// The multi-robot task behind J_C (eq. 11): a reference position of j in i's frame over
// time, with its weight w_C. Formation = constant reference; tracking = a moving one.
#pragma once

#include <string>

#include <Eigen/Core>

#include "obsloc/config/defaults.hpp"

namespace obsloc {

// The `task:` section of default.yaml.
struct TaskParams {
  // "localize" (J_C = 0) or "formation" (section 4.3)
  std::string scenario = defaults::task::scenario;
  // m, constant reference before circle_start
  Eigen::Vector2d formation{defaults::task::formation.data()};
  double w_C = defaults::task::w_C;                    // weight of J_C in the formation scenario
  double circle_start = defaults::task::circle_start;  // s, switch to the circle [r cos t, r sin t]
  double circle_radius = defaults::task::circle_radius;  // m
};

class Task {
 public:
  explicit Task(const TaskParams& params) : params_(params) {}
  // The task of one slot of a formation around robot i: the reference turned by
  // `slot_angle` (rad) about robot i (a swarm's followers on a regular polygon, their
  // circles phase-shifted alike: formation_slot_angle).
  Task(const TaskParams& params, double slot_angle) : params_(params), slot_angle_(slot_angle) {}
  bool active() const { return params_.scenario == "formation"; }
  double weight() const { return active() ? params_.w_C : 0.0; }
  // Reference relative position p~ at time t (s).
  Eigen::Vector2d reference(double t) const;
  const TaskParams& params() const { return params_; }

 private:
  TaskParams params_;
  double slot_angle_ = 0.0;
};

// Follower k's slot (k = 1..robots-1) in the swarm's formation: the paper's reference
// turned by 2 pi (k - 1) / (robots - 1), a regular polygon around robot 0 (follower 1 on
// the paper's point).
double formation_slot_angle(int follower, int robots);

}  // namespace obsloc
