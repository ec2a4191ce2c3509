// One closed-loop trial of an M-robot swarm (sim.robots > 2): swarm simulator -> shared
// ranges -> swarm estimator -> the random baseline of ref. [16] or the swarm NMPC
// (swarm_nmpc.hpp), and its metrics per follower and for the swarm (docs/swarm.md), with
// every message logged (TRIAL_META, SWARM_COMMAND, CONTROLLER_STATUS (NMPC), ODOMETRY_*,
// RANGE, SWARM_GROUND_TRUTH, SWARM_ESTIMATE; lcmtypes/README.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/app/trial.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/sim/metrics.hpp"

namespace obsloc {

struct FollowerResult {
  int robot = 1;
  TrialMetrics metrics;            // convergence time per axis, last-window RMSE
  std::optional<double> t_conv;    // the latest of its three axes' (none: not converged)
  double nees_mean = 0.0;          // e^T P^-1 e over the last window (3 dof)
  // The formation task: the truth's distance to the follower's slot, RMSE over the last
  // window (metrics.last_window; none: no formation task).
  std::optional<double> tracking_rmse_last;
};

struct SwarmTrialResult {
  std::string controller, estimator, range_pairs;
  std::uint64_t seed = 0;
  int trial_index = -1;
  int robots = 0;
  std::vector<FollowerResult> followers;
  bool converged = false;                  // every follower on every axis
  std::optional<double> t_conv_slowest;    // the slowest follower's t_conv (if all converged)
  double rmse_pooled[3] = {0.0, 0.0, 0.0}; // x, y, psi over every follower's last window
  double nees_mean = 0.0;                  // over followers
  double min_distance = 0.0;               // m, closest any two robots came
  // The formation task, the followers' distances to their slots: RMSE from t_conv_slowest to
  // the end (none: no task, or not every follower converged), RMSE and largest over the last
  // window (none: no task).
  std::optional<double> tracking_rmse_after_conv, tracking_rmse_last, tracking_max_last;
  long ranges = 0;                         // ranges measured (all pairs)
  long reseeds = 0;                        // joint: followers put back to their pair estimate
  double wall_s = 0.0;
};

// Runs one swarm trial (config.sim.robots > 2). Throws std::invalid_argument for what the
// swarm cannot do yet (the sensor faults) and for a bad set-up; std::runtime_error
// on I/O failure (the log is then left as .part).
SwarmTrialResult run_swarm_trial(const LoadedConfig& config, const TrialSpec& spec);

// The JSON object of `obsloc sim --robots M --json` (M > 2).
nlohmann::ordered_json to_json(const SwarmTrialResult& r);

}  // namespace obsloc
