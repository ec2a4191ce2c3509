// The swarm estimator over a recorded swarm flight.
#include "obsloc/app/swarm_replay.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>

#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/sample_clock.hpp"
#include "obsloc/app/swarm_controller_runner.hpp"
#include "obsloc/app/swarm_tally.hpp"
#include "obsloc/estimation/joint_swarm_estimator.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/message_sink.hpp"
#include "solve_summary.hpp"
#include "swarm_prediction.hpp"

namespace obsloc {

SwarmReplayOutput run_swarm_replay(const SwarmFlightLog& log, const LoadedConfig& loaded,
                                   const std::string& log_path, const SwarmReplayOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Config& cfg = loaded.config;
  const int M = log.robots;
  if (cfg.sim.robots != M) {
    throw std::invalid_argument(log.source + ": " + std::to_string(M) + " robots, but the configuration has sim.robots = " +
                                std::to_string(cfg.sim.robots));
  }
  const double dt = cfg.trial.dt;
  const auto estimator = make_swarm_estimator(cfg.estimator.swarm, M, cfg.estimator, cfg.ekf);
  const std::uint64_t seed = log.meta ? static_cast<std::uint64_t>(log.meta->seed) : options.seed;
  std::unique_ptr<SwarmControllerRunner> whatif;
  if (!options.whatif_controller.empty()) {
    whatif = std::make_unique<SwarmControllerRunner>(options.whatif_controller, cfg, M, seed);
  }
  MessageSink sink(log_path, "");
  const std::int64_t utime0 = log.samples.empty() ? 0 : log.samples.front().utime;
  sink.write(run_meta(log.meta ? log.meta->controller : "replay",
                      log.meta ? static_cast<std::uint64_t>(log.meta->seed) : 0,
                      log.meta ? log.meta->trial : -1, loaded, utime0));
  std::vector<std::int64_t> utimes;
  for (const auto& s : log.samples) utimes.push_back(s.utime);
  const SampleClock clock(utimes, utime0, dt);

  SwarmReplayOutput out;
  SwarmTally tally(cfg, M);
  std::vector<BodyVelocity> velocity(static_cast<std::size_t>(M), BodyVelocity::Zero());
  std::vector<double> height(static_cast<std::size_t>(M), 0.0);
  long ranges = 0, substeps = 0;
  SolveSummary whatif_solve;
  long whatif_commands = 0;
  for (std::size_t n = 0; n < log.samples.size(); ++n) {
    const SwarmFlightSample& s = log.samples[n];
    for (std::size_t r = 0; r < s.odometry.size(); ++r) {
      if (!s.odometry[r]) continue;
      velocity[r] = BodyVelocity(s.odometry[r]->vx, s.odometry[r]->vy, s.odometry[r]->yaw_rate);
      height[r] = s.odometry[r]->height;
    }
    if (n > 0) substeps += predict_swarm_interval(*estimator, velocity, s.utime - log.samples[n - 1].utime, dt);
    const std::size_t first_row = out.rows.size();
    for (int k = 1; k < M; ++k) {
      EstimateRow row;
      row.t = clock.time(s.utime);
      row.utime = s.utime;
      row.follower = k;
      out.rows.push_back(row);
    }
    for (const RangeRecord& r : s.ranges) {
      const MeasurementUpdate u = estimator->update(RobotPair{r.from_robot, r.to_robot}, r.range, height);
      ++ranges;
      const int lo = std::min(r.from_robot, r.to_robot), hi = std::max(r.from_robot, r.to_robot);
      if (hi < 1 || hi >= M) continue;
      if (lo == 0) {
        EstimateRow& row = out.rows[first_row + static_cast<std::size_t>(hi - 1)];
        row.range = r.range;
        row.update = u;
      } else {
        ++out.rows[first_row + static_cast<std::size_t>(lo - 1)].other_ranges;
        ++out.rows[first_row + static_cast<std::size_t>(hi - 1)].other_ranges;
      }
    }
    out.estimates.push_back(swarm_estimate_record(s.utime, *estimator));
    sink.write(out.estimates.back());
    if (whatif) {
      const std::int64_t step = clock.on_grid() ? clock.step(s.utime) : static_cast<std::int64_t>(n);
      const std::vector<BodyVelocity>& u = whatif->command(out.estimates.back(), step, clock.time(s.utime));
      sink.write(SwarmCommandRecord{s.utime, whatif->name(), u}, channel::kWhatIfSwarmCommand);
      if (whatif->reports_status()) {
        sink.write(StatusRecord{s.utime, whatif->name(), whatif->status()}, channel::kWhatIfControllerStatus);
        whatif_solve.ms.push_back(whatif->status().solve_ms);
      }
      ++whatif_commands;
    }
    const bool truth = s.truth && static_cast<int>(s.truth->relative.size()) == M - 1;
    for (int k = 1; k < M; ++k) {
      EstimateRow& row = out.rows[first_row + static_cast<std::size_t>(k - 1)];
      row.x = estimator->state(k);
      row.P = estimator->covariance(k);
      row.hypotheses = estimator->hypotheses(k);
      if (truth) set_truth(row, s.truth->relative[static_cast<std::size_t>(k - 1)]);
    }
    if (truth) {
      for (int k = 1; k < M; ++k) {
        tally.estimate(clock.time(s.utime), k, estimator->state(k), estimator->covariance(k),
                       s.truth->relative[static_cast<std::size_t>(k - 1)]);
      }
      tally.poses(s.truth->poses);
    }
  }
  sink.finish();
  for (int k = 1; k < M; ++k) {
    std::vector<EstimateRow> follower;
    follower.reserve(log.samples.size());
    for (const EstimateRow& row : out.rows)
      if (row.follower == k) follower.push_back(row);
    out.recording.push_back(recording_metrics(follower, cfg.metrics));
  }

  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (!tally.empty()) {
    SwarmTrialResult r;
    r.controller = log.meta ? log.meta->controller : "replay";
    r.estimator = estimator->name();
    r.range_pairs = cfg.sim.range_pairs;
    r.seed = log.meta ? static_cast<std::uint64_t>(log.meta->seed) : 0;
    r.trial_index = log.meta ? log.meta->trial : -1;
    r.robots = M;
    r.ranges = ranges;
    if (const auto* joint = dynamic_cast<const JointSwarmEstimator*>(estimator.get())) r.reseeds = joint->reseeds();
    tally.fill(r);
    r.wall_s = wall_s;
    out.result = r;
  }
  auto& rep = out.report;
  rep["source"] = log.source;
  rep["input"] = log.stats.to_json();
  rep["robots"] = M;
  rep["samples"] = log.samples.size();
  rep["estimates"] = out.estimates.size();
  rep["ranges"] = ranges;
  rep["prediction_substeps"] = substeps;
  rep["ground_truth"] = log.has_truth();
  rep["on_step_grid"] = clock.on_grid();
  rep["estimator"] = estimator->name();
  nlohmann::ordered_json rec = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < out.recording.size(); ++k) {
    nlohmann::ordered_json j = {{"follower", k + 1}};
    j.update(to_json(out.recording[k]));
    rec.push_back(j);
  }
  rep["metrics_params"] = {{"position_threshold", cfg.metrics.position_threshold},
                           {"yaw_threshold", cfg.metrics.yaw_threshold},
                           {"last_window", cfg.metrics.last_window}};
  rep["recording"] = rec;
  if (whatif) {
    nlohmann::ordered_json w;
    w["controller"] = whatif->name();
    w["channel"] = channel::kWhatIfSwarmCommand;
    w["commands"] = whatif_commands;
    w["seed"] = {{"value", seed}, {"from", log.meta ? "TRIAL_META" : "--seed (the recording has none)"}};
    if (whatif->reports_status()) {
      w["status_channel"] = channel::kWhatIfControllerStatus;
      w["solver_failures"] = whatif->status().solver_failures;
      w["solve_ms"] = whatif_solve.to_json();
    }
    rep["whatif"] = w;
  }
  rep["wall_s"] = wall_s;
  return out;
}

std::optional<SwarmTrialResult> evaluate_swarm_estimates(const SwarmFlightLog& log, const Config& cfg) {
  const int M = log.robots;
  if (cfg.sim.robots != M) {
    throw std::invalid_argument(log.source + ": " + std::to_string(M) + " robots, but the configuration has sim.robots = " +
                                std::to_string(cfg.sim.robots));
  }
  std::map<std::int64_t, const SwarmTruthRecord*> truth;
  std::vector<std::int64_t> utimes;
  long ranges = 0;
  for (const SwarmFlightSample& s : log.samples) {
    utimes.push_back(s.utime);
    ranges += static_cast<long>(s.ranges.size());
    if (s.truth && static_cast<int>(s.truth->relative.size()) == M - 1) truth[s.utime] = &*s.truth;
  }
  const SampleClock clock(utimes, utimes.empty() ? 0 : utimes.front(), cfg.trial.dt);
  SwarmTally tally(cfg, M);
  std::string estimator;
  for (const SwarmEstimateRecord& e : log.estimates) {
    const auto t = truth.find(e.utime);
    if (t == truth.end() || static_cast<int>(e.followers.size()) != M - 1) continue;
    for (int k = 1; k < M; ++k) {
      const FollowerEstimate& f = e.followers[static_cast<std::size_t>(k - 1)];
      tally.estimate(clock.time(e.utime), k, f.x, f.P, t->second->relative[static_cast<std::size_t>(k - 1)]);
    }
    tally.poses(t->second->poses);
    estimator = e.estimator;
  }
  if (tally.empty()) return std::nullopt;
  SwarmTrialResult r;
  r.controller = log.meta ? log.meta->controller : "replay";
  r.estimator = estimator;
  r.range_pairs = cfg.sim.range_pairs;
  r.seed = log.meta ? static_cast<std::uint64_t>(log.meta->seed) : 0;
  r.trial_index = log.meta ? log.meta->trial : -1;
  r.robots = M;
  r.ranges = ranges;
  tally.fill(r);
  return r;
}

}  // namespace obsloc
