// Replay of a swarm's recording (sim.robots > 2): the swarm estimator over every robot's
// logged odometry and ranges, writing a log of its estimates (SWARM_ESTIMATE) and, when the
// recording has SWARM_GROUND_TRUTH, the metrics of `obsloc sim --robots M --json`. Optionally
// a what-if swarm controller (the random baseline or the swarm NMPC, run as the trial runs
// it) says what it would have commanded at each replayed estimate (WHATIF_SWARM_COMMAND,
// WHATIF_CONTROLLER_STATUS).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/app/recording_metrics.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/swarm_flight_log.hpp"

namespace obsloc {

struct SwarmReplayOptions {
  std::string whatif_controller;  // "" for none, else "nmpc" or "random"
  std::uint64_t seed = 1;         // the what-if random baseline's seed (TRIAL_META's if any)
};

struct SwarmReplayOutput {
  std::vector<SwarmEstimateRecord> estimates;  // one per sample
  // estimates.csv: per sample one row per follower (1..M-1); a row's range is the 0-k range
  // at that sample, other_ranges the ranges k-l fused there.
  std::vector<EstimateRow> rows;
  std::vector<RecordingMetrics> recording;     // per follower 1..M-1 (index k - 1)
  std::optional<SwarmTrialResult> result;      // when the recording has ground truth
  nlohmann::ordered_json report;
};

// Each sample predicts from the previous one with every robot's velocities (a robot without
// odometry there holds its last; sub-steps of at most trial.dt), then fuses its ranges in log
// order. `config` must have sim.robots equal to the log's robot count. The what-if controller
// answers every sample's estimate at the sample's step on the trial.dt grid (its number when
// the times are irregular) and time, with the configured task: over an in-process trial's log
// it commands what the trial commanded. Throws std::invalid_argument for a mismatch or an
// unknown controller, std::runtime_error on I/O failure.
SwarmReplayOutput run_swarm_replay(const SwarmFlightLog& log, const LoadedConfig& config,
                                   const std::string& log_path,
                                   const SwarmReplayOptions& options = {});

// The metrics of `obsloc sim --robots M --json` from a recording's own SWARM_ESTIMATE messages
// against its SWARM_GROUND_TRUTH at the same utime (times as SampleClock gives them; an
// `obsloc live --robots M` run's evaluation). nullopt when no estimate has truth at its time.
// `reseeds` is 0 (a log does not record them), wall_s 0. Throws std::invalid_argument if
// config.sim.robots is not the log's robot count.
std::optional<SwarmTrialResult> evaluate_swarm_estimates(const SwarmFlightLog& log, const Config& config);

}  // namespace obsloc
