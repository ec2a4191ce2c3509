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
  bool active() const { return params_.scenario == "formation"; }
  double weight() const { return active() ? params_.w_C : 0.0; }
  // Reference relative position p~ at time t (s).
  Eigen::Vector2d reference(double t) const;
  const TaskParams& params() const { return params_; }

 private:
  TaskParams params_;
};

}  // namespace obsloc
