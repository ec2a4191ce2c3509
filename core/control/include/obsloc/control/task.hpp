// The multi-robot task behind J_C (eq. 11): a reference position of j in i's frame over
// time, with its weight w_C. Formation = constant reference; tracking = a moving one.
#pragma once

#include <string>

#include <Eigen/Core>

namespace obsloc {

struct TaskParams {
  std::string scenario = "localize";  // "localize" (J_C = 0) or "formation" (section 4.3)
  Eigen::Vector2d formation{1.0, 1.0};  // m, constant reference before circle_start
  double w_C = 2.0;                     // weight of J_C in the formation scenario
  double circle_start = 15.0;           // s, switch to the circle [r cos t, r sin t]
  double circle_radius = 2.0;           // m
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
