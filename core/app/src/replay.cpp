// Replay of recorded flights and evaluation of recorded estimates.
#include "obsloc/app/replay.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

#include "obsloc/app/controller_factory.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/sample_clock.hpp"
#include "obsloc/app/trial_tally.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/message_sink.hpp"
#include "obsloc/io/records.hpp"
#include "solve_summary.hpp"

namespace obsloc {
namespace {


using Clock = SampleClock;

std::vector<std::int64_t> sample_utimes(const FlightLog& log) {
  std::vector<std::int64_t> u;
  u.reserve(log.samples.size());
  for (const auto& s : log.samples) u.push_back(s.utime);
  return u;
}

// estimates.csv's row of a sample (recording_metrics.hpp sets the truth, error and NEES).
EstimateRow estimate_row(double t, const EstimateRecord& e, const std::optional<double>& range,
                         const std::optional<TruthSample>& truth) {
  EstimateRow row;
  row.t = t;
  row.utime = e.utime;
  row.x = e.x;
  row.P = e.P;
  row.hypotheses = e.hypotheses;
  row.range = range;
  row.update = e.update;
  if (truth) set_truth(row, truth->relative);
  return row;
}

}  // namespace

LoadedConfig replay_config(const FlightLog& log, const std::optional<std::string>& config_path,
                           std::string* source) {
  return replay_config(log.meta, log.source, config_path, source);
}

LoadedConfig replay_config(const std::optional<RunMeta>& meta, const std::string& file,
                           const std::optional<std::string>& config_path, std::string* source) {
  if (config_path) {
    if (source) *source = *config_path;
    return load_config(*config_path);
  }
  if (meta && !meta->config_yaml.empty()) {
    if (source) *source = "TRIAL_META";
    return load_config_text(meta->config_yaml, file + " (TRIAL_META config)");
  }
  if (source) *source = "default";
  return load_config(std::nullopt);
}

std::optional<TrialResult> evaluate_estimates(const FlightLog& log,
                                              const std::vector<EstimateRecord>& estimates,
                                              const Config& cfg) {
  if (log.samples.empty()) return std::nullopt;
  const std::int64_t utime0 = log.samples.front().utime;
  std::map<std::int64_t, const TruthSample*> truth;
  for (const auto& s : log.samples)
    if (s.truth) truth[s.utime] = &*s.truth;

  std::vector<std::int64_t> used;
  for (const auto& e : estimates)
    if (truth.count(e.utime)) used.push_back(e.utime);
  if (used.empty()) return std::nullopt;
  const Clock clock(used, utime0, cfg.trial.dt);

  TrialTally tally(cfg);
  for (const auto& e : estimates) {
    const auto it = truth.find(e.utime);
    if (it != truth.end()) tally.estimate(clock.time(e.utime), e.x, it->second->relative);
  }
  for (const auto& c : log.commands) tally.command(c.u);
  for (const auto& s : log.statuses) tally.status(s.controller, s.status);
  if (!log.references.empty()) {
    std::vector<std::int64_t> ref_utimes;
    for (const auto& ref : log.references) ref_utimes.push_back(ref.utime);
    const Clock ref_clock(ref_utimes, utime0, cfg.trial.dt);
    for (const auto& ref : log.references) {
      const auto it = truth.find(ref.utime);
      if (it != truth.end()) {
        tally.tracking(ref_clock.time(ref.utime), it->second->relative.head<2>(), ref.p);
      }
    }
  }

  TrialResult r;
  r.controller = log.meta ? log.meta->controller
                          : (!log.statuses.empty() ? log.statuses.front().controller : "replay");
  r.seed = log.meta ? static_cast<std::uint64_t>(log.meta->seed) : 0;
  r.trial_index = log.meta ? log.meta->trial : -1;
  tally.fill(r);
  return r;
}

ReplayOutput run_replay(const FlightLog& log, const LoadedConfig& loaded,
                        const ReplayOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Config& cfg = loaded.config;
  ReplayOutput out;
  EstimatorRunner runner(cfg.estimator, cfg.ekf, cfg.trial.dt, options.range_stale_s);
  MessageSink sink(options.log_path, "");
  const Task task(cfg.task);
  const std::uint64_t seed =
      log.meta ? static_cast<std::uint64_t>(log.meta->seed) : options.seed;
  std::unique_ptr<Controller> whatif;
  if (!options.whatif_controller.empty()) whatif = make_controller(options.whatif_controller, cfg, seed);

  sink.write(run_meta(log.meta ? log.meta->controller : "replay", seed,
                      log.meta ? log.meta->trial : -1, loaded,
                      log.samples.empty() ? 0 : log.samples.front().utime));

  const std::int64_t utime0 = log.samples.empty() ? 0 : log.samples.front().utime;
  const Clock clock(sample_utimes(log), utime0, cfg.trial.dt);
  // Held values: vx, vy, yaw rate, height per robot.
  double held[2][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}};
  long held_count[2][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}};
  std::size_t next_cmd = 0, next_status = 0, next_ref = 0;
  SolveSummary whatif_solve;
  ControllerStatus whatif_status;
  long whatif_commands = 0;
  out.estimates.reserve(log.samples.size());

  auto flush_recorded = [&](std::int64_t upto) {
    while (next_cmd < log.commands.size() && log.commands[next_cmd].utime <= upto) {
      sink.write(log.commands[next_cmd++]);
    }
    while (next_status < log.statuses.size() && log.statuses[next_status].utime <= upto) {
      sink.write(log.statuses[next_status++]);
    }
    while (next_ref < log.references.size() && log.references[next_ref].utime <= upto) {
      sink.write(log.references[next_ref++]);
    }
  };

  for (std::size_t n = 0; n < log.samples.size(); ++n) {
    const FlightSample& s = log.samples[n];
    for (int r = 0; r < 2; ++r) {
      const OdometryReading& o = s.odometry[r];
      const std::optional<double>* v[4] = {&o.vx, &o.vy, &o.yaw_rate, &o.height};
      for (int f = 0; f < 4; ++f) {
        if (v[f]->has_value()) {
          held[r][f] = **v[f];
        } else if (n > 0) {
          ++held_count[r][f];  // missing after the first sample: the last value held
        }
      }
      if (o.any()) sink.write(OdometryRecord{s.utime, r, held[r][0], held[r][1], held[r][2], held[r][3]});
    }
    Input u;
    u << held[0][0], held[0][1], held[0][2], held[1][0], held[1][1], held[1][2];
    const double dh = held[1][3] - held[0][3];
    if (s.range) sink.write(RangeRecord{s.utime, 0, 1, *s.range});
    try {
      runner.advance(s.utime, u, dh, s.range);
    } catch (const std::invalid_argument& e) {
      // A jump the recording's own messages confirm (a stray time stamp was dropped by the
      // reader): name the file and the sample.
      throw FlightLogError(log.source + ": sample " + std::to_string(n + 1) + " of " +
                           std::to_string(log.samples.size()) + ": " + e.what());
    }
    if (s.truth && s.truth->has_poses) {  // the relative truth as recorded
      sink.write(TruthRecord{s.utime, s.truth->relative, s.truth->pose_i, s.truth->pose_j});
    }
    const EstimateRecord est = estimate_record(runner);
    sink.write(est);
    out.estimates.push_back(est);
    out.rows.push_back(estimate_row(clock.time(s.utime), est, s.range, s.truth));
    flush_recorded(s.utime);
    if (whatif) {
      ControllerInput in;
      in.step = clock.on_grid() ? clock.step(s.utime) : static_cast<std::int64_t>(n);
      in.t = clock.time(s.utime);
      in.estimate = runner.state();
      in.covariance = runner.covariance();
      in.task = task.active() ? &task : nullptr;
      const Input cmd = whatif->command(in, whatif_status);
      sink.write(CommandRecord{s.utime, cmd}, channel::kWhatIfVelocityCommand);
      sink.write(StatusRecord{s.utime, whatif->name(), whatif_status},
                 channel::kWhatIfControllerStatus);
      if (whatif->name() == "nmpc") whatif_solve.ms.push_back(whatif_status.solve_ms);
      ++whatif_commands;
    }
  }
  flush_recorded(INT64_MAX);
  sink.finish();

  out.result = evaluate_estimates(log, out.estimates, cfg);
  out.recording = recording_metrics(out.rows, cfg.metrics);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (out.result) {
    out.result->wall_s = wall_s;
    out.result->seed = seed;  // replay.lcm's TRIAL_META seed (the recording's, else options.seed)
  }

  auto& rep = out.report;
  rep["source"] = log.source;
  rep["input"] = log.stats.to_json();
  rep["samples"] = log.samples.size();
  rep["estimates"] = out.estimates.size();
  rep["ground_truth"] = log.has_truth();
  rep["on_step_grid"] = clock.on_grid();
  const auto& es = runner.stats();
  nlohmann::ordered_json e;
  e["prediction_substeps"] = es.prediction_substeps;
  e["split_intervals"] = es.split_intervals;
  e["ranges_used"] = es.ranges_used;
  e["ranges_gated"] = es.ranges_gated;
  e["estimates_without_range"] = es.estimates_without_range;
  e["range_outages"] = es.range_outages;
  e["longest_range_gap_s"] = es.longest_range_gap_s;
  e["longest_interval_s"] = es.longest_interval_s;
  e["range_stale_s"] = options.range_stale_s;
  e["final_hypotheses"] = runner.hypotheses();
  // Recorded messages carry their arrival times: a fusion lag cannot be applied to them.
  if (cfg.estimator.fusion_lag > 0.0) e["fusion_lag_s_not_applied"] = cfg.estimator.fusion_lag;
  rep["estimator"] = e;
  const char* robot[2] = {"i", "j"};
  const char* field[4] = {"vx", "vy", "yaw_rate", "height"};
  nlohmann::ordered_json held_json = nlohmann::ordered_json::object();
  for (int r = 0; r < 2; ++r)
    for (int f = 0; f < 4; ++f)
      if (held_count[r][f] > 0) held_json[std::string(robot[r]) + "." + field[f]] = held_count[r][f];
  rep["held_values"] = held_json;
  rep["seed"] = {{"value", seed}, {"from", log.meta ? "TRIAL_META" : "--seed (the recording has none)"}};
  rep["metrics_params"] = {{"position_threshold", cfg.metrics.position_threshold},
                           {"yaw_threshold", cfg.metrics.yaw_threshold},
                           {"last_window", cfg.metrics.last_window}};
  rep["recording"] = to_json(out.recording);
  if (whatif) {
    nlohmann::ordered_json w;
    w["controller"] = whatif->name();
    w["channel"] = channel::kWhatIfVelocityCommand;
    w["commands"] = whatif_commands;
    w["solver_failures"] = whatif_status.solver_failures;
    if (!whatif_solve.ms.empty()) w["solve_ms"] = whatif_solve.to_json();
    rep["whatif"] = w;
  }
  rep["wall_s"] = wall_s;
  return out;
}

}  // namespace obsloc
