// One closed-loop trial: simulator -> measurements -> EKF -> controller -> commands, with
// every message logged, and the trial's metrics.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "obsloc/app/trial_series.hpp"
#include "obsloc/control/controller.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/sim/metrics.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {

struct TrialSpec {
  std::string controller = "random";  // "random" or "nmpc"
  std::uint64_t seed = 1;
  int trial_index = -1;               // index within a campaign (-1: a single sim)
  std::string log_path;               // LCM event log ("" for none)
  std::string lcm_url;                // also publish live ("" for none)
  // The paper's example trial: robot i's yaw set to 0 and robot j's to this (rad).
  std::optional<double> relative_yaw;
  // Called with (steps done, steps in all) every kProgressSteps steps and at the end, from the
  // trial's thread (`obsloc sim` prints progress on long runs); empty: not called.
  std::function<void(std::int64_t done, std::int64_t steps)> progress;
};

inline constexpr std::int64_t kProgressSteps = 1000;  // 10 s of trial time at the default dt

struct SolveStats {
  double median = 0.0, p99 = 0.0, max = 0.0;  // ms
};

struct TrialResult {
  std::string controller;
  std::uint64_t seed = 0;
  int trial_index = -1;
  TrialMetrics metrics;
  double min_distance = 0.0;    // m, smallest true horizontal distance ||p||
  double max_abs_input = 0.0;   // m/s, largest commanded velocity component
  std::optional<SolveStats> solve_ms;  // NMPC only
  int solver_failures = 0;
  long estimator_restarts = 0;  // the bank's restarts on inconsistent innovations
  double max_violation_dynamics = 0.0;
  double max_violation_d_safe = 0.0;
  double max_violation_position = 0.0;
  double iterations_mean = 0.0;       // NMPC solver iterations per step
  std::optional<double> tracking_rmse_before;  // formation: ||p - p~|| RMSE before circle_start
  std::optional<double> tracking_rmse_after;   // and after
  double wall_s = 0.0;
};

// What a caller brings to a trial besides its spec (the Python module: a controller written
// in Python, the per-step values as arrays). Neither is owned; both may be null.
struct TrialHooks {
  Controller* controller = nullptr;  // flown instead of spec.controller's (its name is logged)
  TrialSeries* series = nullptr;     // filled with the trial's per-step values
};

// Runs one trial. Throws std::runtime_error on I/O failures (the log is then left as .part).
TrialResult run_trial(const LoadedConfig& config, const TrialSpec& spec);
TrialResult run_trial(const LoadedConfig& config, const TrialSpec& spec, const TrialHooks& hooks);

// The JSON object of `obsloc sim --json` (nulls for what does not apply).
nlohmann::ordered_json to_json(const TrialResult& r);

// The trial's simulator: drawn from `seed`; with relative_yaw, the paper's example start
// (robot i's yaw 0, robot j's this, positions as drawn).
Simulator trial_simulator(const SimParams& params, std::uint64_t seed,
                          const std::optional<double>& relative_yaw);

}  // namespace obsloc
