// Replay: the estimator run over a recorded flight (an LCM log or a flight CSV), writing a
// log with its estimates and, when the recording has ground truth, the same metrics as
// `obsloc sim --json`. Optionally a what-if controller says what it would have commanded at
// each estimate (channel WHATIF_VELOCITY_COMMAND, docs/live.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/app/recording_metrics.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/estimates_csv.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/records.hpp"

namespace obsloc {

struct ReplayOptions {
  std::string log_path;           // LCM log to write ("" for none)
  std::string whatif_controller;  // "" for none, else "nmpc" or "random"
  std::uint64_t seed = 1;         // the what-if random controller's seed (TRIAL_META's if any)
  double range_stale_s = 0.5;     // s without a range that counts as an outage
};

struct ReplayOutput {
  std::vector<EstimateRecord> estimates;       // one per sample, in time order
  std::vector<EstimateRow> rows;               // the same with range, truth, error, NEES: estimates.csv
  RecordingMetrics recording;                  // the long-recording figures of `rows`
  // When the recording has ground truth; its seed is the replay's (TRIAL_META's if the
  // recording has one, else options.seed), as replay.lcm's TRIAL_META says.
  std::optional<TrialResult> result;
  nlohmann::ordered_json report;               // input, estimator and what-if statistics
};

// Runs the estimator over `log`. Each sample predicts from the previous one with its
// velocities (a missing value holds the robot's last one; 0 before the first), then applies
// its range. Throws std::runtime_error on I/O failure.
ReplayOutput run_replay(const FlightLog& log, const LoadedConfig& config,
                        const ReplayOptions& options);

// Metrics of `estimates` against the log's ground truth, matched by utime, as run_trial
// computes them (times k * dt when the utimes lie on the trial.dt grid from the first
// sample, else microseconds / 1e6), with the controller figures (solve times, violations,
// tracking) taken from the log's recorded CONTROLLER_STATUS, VELOCITY_COMMAND and
// FORMATION_REFERENCE. nullopt when no estimate has truth at its time. wall_s is 0.
std::optional<TrialResult> evaluate_estimates(const FlightLog& log,
                                              const std::vector<EstimateRecord>& estimates,
                                              const Config& config);

// The configuration a recording was made with: `config_path` if given, else the log's
// TRIAL_META config, else the default. `source` says which.
LoadedConfig replay_config(const FlightLog& log, const std::optional<std::string>& config_path,
                           std::string* source = nullptr);
// The same from a recording's TRIAL_META (if any); `file` names the recording in messages.
LoadedConfig replay_config(const std::optional<RunMeta>& meta, const std::string& file,
                           const std::optional<std::string>& config_path, std::string* source = nullptr);

}  // namespace obsloc
