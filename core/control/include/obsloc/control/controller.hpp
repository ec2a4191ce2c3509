// The interface every velocity controller implements (the random baseline, the NMPC).
#pragma once

#include <cstdint>
#include <string>

#include "obsloc/model/types.hpp"

namespace obsloc {

class Task;

// What a controller knows when it picks the next command.
struct ControllerInput {
  std::int64_t step = 0;  // control step index
  double t = 0.0;         // s
  State estimate = State::Zero();          // current EKF estimate
  Covariance covariance = Covariance::Identity();
  const Task* task = nullptr;              // reference for J_C; null = no task
};

// What a controller reports about one step (published as controller_status_t).
struct ControllerStatus {
  double solve_ms = 0.0;
  int iterations = 0;
  double cost = 0.0;
  double cost_observability = 0.0;
  double f_O = 0.0;            // eq. 6 at the estimate and the applied input
  std::string termination;
  bool fallback = false;
  int solver_failures = 0;     // cumulative
  double max_violation_dynamics = 0.0;
  double max_violation_d_safe = 0.0;
  double max_violation_position = 0.0;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  // The command u = [vix, viy, ri, vjx, vjy, rj] to fly for the next step.
  virtual Input command(const ControllerInput& in, ControllerStatus& status) = 0;
};

}  // namespace obsloc
