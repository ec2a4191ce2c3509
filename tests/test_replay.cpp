// Replay: a sim log (and its exported CSV) replayed gives the in-process estimates and
// metrics; the what-if controller; bad events in LCM logs are counted, not fatal.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <lcm/lcm-cpp.hpp>

#include "obsloc/model/steps.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/io/flight_log.hpp"
#include "lcm_test_messages.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

using test::command_input;
using test::command_message;
using test::odometry_message;
using test::range_message;

namespace fs = std::filesystem;

std::string temp_path(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / "obsloc_test_replay";
  fs::create_directories(dir);
  return (dir / name).string();
}

LoadedConfig short_config(double duration, const std::string& extra = "") {
  return load_config_text("trial:\n  duration: " + std::to_string(duration) + "\n" + extra, "test");
}

struct SimRun {
  TrialResult result;
  FlightLog log;  // the sim log as read back (estimates and commands recorded)
};

SimRun run_sim(const std::string& name, const std::string& controller, std::uint64_t seed,
               double duration, const std::string& extra = "") {
  const LoadedConfig cfg = short_config(duration, extra);
  TrialSpec spec;
  spec.controller = controller;
  spec.seed = seed;
  spec.log_path = temp_path(name);
  SimRun run{run_trial(cfg, spec), {}};
  run.log = read_lcm_flight_log(spec.log_path);
  return run;
}

void expect_same_estimates(const std::vector<EstimateRecord>& a,
                           const std::vector<EstimateRecord>& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].utime, b[k].utime) << k;
    for (int i = 0; i < 3; ++i) ASSERT_NEAR(a[k].x[i], b[k].x[i], tol) << "at utime " << a[k].utime;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(a[k].P(r, c), b[k].P(r, c), tol);
    ASSERT_EQ(a[k].update.used, b[k].update.used);
    ASSERT_EQ(a[k].hypotheses, b[k].hypotheses);
  }
}

nlohmann::ordered_json without_wall(nlohmann::ordered_json j) {
  j.erase("wall_s");
  return j;
}

TEST(Replay, SimLogGivesTheInProcessEstimatesAndMetrics) {
  const SimRun sim = run_sim("sim_random.lcm", "random", 5, 8.0);
  ASSERT_EQ(sim.log.estimates.size(), 801u);
  const LoadedConfig cfg = replay_config(sim.log, std::nullopt);
  ReplayOptions opt;
  opt.log_path = temp_path("replay_random.lcm");
  const ReplayOutput out = run_replay(sim.log, cfg, opt);
  expect_same_estimates(out.estimates, sim.log.estimates, 0.0);  // bit for bit
  ASSERT_TRUE(out.result);
  EXPECT_EQ(without_wall(to_json(*out.result)), without_wall(to_json(sim.result)));

  // The replay log holds the same channels the analysis reads, with the new estimates.
  const FlightLog again = read_lcm_flight_log(opt.log_path);
  expect_same_estimates(again.estimates, sim.log.estimates, 0.0);
  EXPECT_EQ(again.commands.size(), sim.log.commands.size());
  EXPECT_EQ(again.samples.size(), sim.log.samples.size());
  ASSERT_TRUE(again.meta);
  EXPECT_EQ(again.meta->controller, "random");
}

// One estimator driver: the fusion lag (and every other estimator option) applies in replay
// as in the trial, so a replay of a lagged trial's log gives its estimates bit for bit.
TEST(Replay, SimLogWithAFusionLagGivesTheInProcessEstimates) {
  const SimRun sim = run_sim("sim_lag.lcm", "random", 6, 6.0, "estimator:\n  fusion_lag: 0.05\n");
  const LoadedConfig cfg = replay_config(sim.log, std::nullopt);
  ASSERT_EQ(whole_steps(cfg.config.estimator.fusion_lag, cfg.config.trial.dt), 5);
  ReplayOptions opt;
  opt.log_path = temp_path("replay_lag.lcm");
  const ReplayOutput out = run_replay(sim.log, cfg, opt);
  expect_same_estimates(out.estimates, sim.log.estimates, 0.0);
  // and the lag did change the estimates: the same trial without it differs
  const SimRun plain = run_sim("sim_nolag.lcm", "random", 6, 6.0);
  ASSERT_EQ(plain.log.estimates.size(), sim.log.estimates.size());
  double diff = 0.0;
  for (std::size_t k = 0; k < plain.log.estimates.size(); ++k)
    diff = std::max(diff, std::abs(plain.log.estimates[k].x[0] - sim.log.estimates[k].x[0]));
  EXPECT_GT(diff, 1e-6);
}

TEST(Replay, ExportedCsvGivesTheInProcessEstimates) {
  const SimRun sim = run_sim("sim_csv.lcm", "random", 9, 6.0, "sim:\n  range_period_steps: 3\n");
  std::stringstream csv;
  write_flight_csv(sim.log, csv);
  const FlightLog from_csv = read_flight_csv(csv, "exported.csv");
  EXPECT_EQ(from_csv.samples.size(), sim.log.samples.size());
  // The CSV does not carry the configuration: give the one of the run.
  const LoadedConfig cfg = replay_config(sim.log, std::nullopt);
  const ReplayOutput out = run_replay(from_csv, cfg, ReplayOptions{});
  expect_same_estimates(out.estimates, sim.log.estimates, 1e-12);
  ASSERT_TRUE(out.result);
  const auto a = to_json(*out.result), b = to_json(sim.result);
  EXPECT_EQ(a["t_conv"], b["t_conv"]);
  EXPECT_EQ(a["rmse_last5"], b["rmse_last5"]);
  EXPECT_EQ(a["min_distance"], b["min_distance"]);
  EXPECT_EQ(a["controller"], "replay");  // a CSV has no TRIAL_META
}

TEST(Replay, WhatIfRandomReproducesTheRecordedRandomCommands) {
  // The random baseline's commands depend only on the seed and the step, so a what-if random
  // controller on a random run's log must say exactly what was flown.
  const SimRun sim = run_sim("sim_whatif.lcm", "random", 4, 4.0);
  const LoadedConfig cfg = replay_config(sim.log, std::nullopt);
  ReplayOptions opt;
  opt.log_path = temp_path("replay_whatif.lcm");
  opt.whatif_controller = "random";
  run_replay(sim.log, cfg, opt);
  lcm::LogFile file(opt.log_path, "r");
  std::vector<velocity_command_t> whatif;
  while (const lcm::LogEvent* ev = file.readNextEvent()) {
    if (ev->channel != channel::kWhatIfVelocityCommand) continue;
    velocity_command_t m;
    ASSERT_TRUE(decode_message(ev->data, static_cast<std::size_t>(ev->datalen), m));
    whatif.push_back(m);
  }
  ASSERT_EQ(whatif.size(), sim.log.samples.size());  // one per estimate
  ASSERT_EQ(sim.log.commands.size(), sim.log.samples.size() - 1);
  for (std::size_t k = 0; k < sim.log.commands.size(); ++k) {
    EXPECT_EQ(whatif[k].utime, sim.log.commands[k].utime);
    EXPECT_EQ(command_input(whatif[k]), sim.log.commands[k].u) << k;
  }
}

TEST(Replay, WhatIfNmpcCommandsWithinBounds) {
  const SimRun sim = run_sim("sim_whatif_nmpc.lcm", "random", 2, 1.0);
  const LoadedConfig cfg = replay_config(sim.log, std::nullopt);
  ReplayOptions opt;
  opt.log_path = temp_path("replay_whatif_nmpc.lcm");
  opt.whatif_controller = "nmpc";
  const ReplayOutput out = run_replay(sim.log, cfg, opt);
  ASSERT_TRUE(out.report.contains("whatif"));
  EXPECT_EQ(out.report["whatif"]["commands"].get<long>(), static_cast<long>(sim.log.samples.size()));
  EXPECT_EQ(out.report["whatif"]["solve_ms"]["count"].get<long>(),
            static_cast<long>(sim.log.samples.size()));
  lcm::LogFile file(opt.log_path, "r");
  long n = 0, moving = 0;
  while (const lcm::LogEvent* ev = file.readNextEvent()) {
    if (ev->channel != channel::kWhatIfVelocityCommand) continue;
    velocity_command_t m;
    ASSERT_TRUE(decode_message(ev->data, static_cast<std::size_t>(ev->datalen), m));
    for (double v : {m.vi[0], m.vi[1], m.vj[0], m.vj[1]}) {
      ASSERT_TRUE(std::isfinite(v));
      EXPECT_LE(std::abs(v), cfg.config.nmpc.v_max + 1e-9);
      if (std::abs(v) > 0.1) ++moving;
    }
    ++n;
  }
  EXPECT_EQ(n, static_cast<long>(sim.log.samples.size()));
  EXPECT_GT(moving, n);  // it does command motion
  // The estimates are the estimator's alone: the what-if does not change them.
  expect_same_estimates(out.estimates, sim.log.estimates, 0.0);
}

TEST(Replay, BadEventsInAnLcmLogAreCountedAndSkipped) {
  const std::string path = temp_path("bad_events.lcm");
  {
    lcm::LogFile file(path, "w");
    std::int64_t n = 0;
    auto put = [&](const std::string& ch, const std::vector<std::uint8_t>& bytes) {
      lcm::LogEvent ev;
      ev.eventnum = n++;
      ev.timestamp = n;
      ev.channel = ch;
      ev.datalen = static_cast<std::int32_t>(bytes.size());
      ev.data = const_cast<std::uint8_t*>(bytes.data());
      ASSERT_EQ(file.writeEvent(&ev), 0);
    };
    auto enc = [](const auto& m) {
      std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
      m.encode(b.data(), 0, static_cast<int>(b.size()));
      return b;
    };
    for (int k = 0; k <= 20; ++k) {
      const std::int64_t u = k * 10000;
      put("ODOMETRY_I", enc(odometry_message(u, 0, 0.5, 0.0, 0.0, 1.0)));
      put("ODOMETRY_J", enc(odometry_message(u, 1, -0.5, 0.2, 0.0, 1.0)));
      if (k > 0) put("RANGE", enc(range_message(u, 2.0)));
    }
    put("ODOMETRY_I", {1, 2, 3});                                                // garbage
    put("ODOMETRY_J", enc(range_message(50000, 2.0)));                           // wrong type
    put("ODOMETRY_I", enc(odometry_message(60000, 0, std::nan(""), 0, 0, 1)));  // NaN
    put("ODOMETRY_J", enc(odometry_message(60000, 0, 0, 0, 0, 1)));             // robot 0 on J
    put("RANGE", enc(range_message(70000, -1.0)));                              // negative
    put("RANGE", enc(range_message(70000, INFINITY)));                          // inf
    std::vector<std::uint8_t> trailing = enc(range_message(80000, 1.0));
    trailing.push_back(0);
    put("RANGE", trailing);                                                     // a byte too many
    put("SOMETHING_ELSE", {0});
    controller_status_t s{};
    s.controller = "x";
    std::vector<std::uint8_t> bad_string = enc(s);
    // The string length field follows the 8-byte hash and the 8-byte utime: set it to -5.
    bad_string[16] = 0xff, bad_string[17] = 0xff, bad_string[18] = 0xff, bad_string[19] = 0xfb;
    put("CONTROLLER_STATUS", bad_string);  // the lcm-gen decoder throws on this one
  }
  // A cut-off event at the end.
  {
    std::ofstream out(path, std::ios::binary | std::ios::app);
    const unsigned char sync[] = {0xED, 0xA1, 0xDA, 0x01, 0, 0, 0};
    out.write(reinterpret_cast<const char*>(sync), sizeof(sync));
  }
  const FlightLog log = read_lcm_flight_log(path);
  EXPECT_EQ(log.samples.size(), 21u);
  EXPECT_EQ(log.stats.malformed.at("ODOMETRY_I"), 1);
  EXPECT_EQ(log.stats.malformed.at("ODOMETRY_J"), 1);
  EXPECT_EQ(log.stats.malformed.at("RANGE"), 1);
  EXPECT_EQ(log.stats.malformed.at("CONTROLLER_STATUS"), 1);
  EXPECT_EQ(log.stats.invalid.at("ODOMETRY_I"), 1);
  EXPECT_EQ(log.stats.invalid.at("ODOMETRY_J"), 1);
  EXPECT_EQ(log.stats.invalid.at("RANGE"), 2);
  EXPECT_EQ(log.stats.other_channels.at("SOMETHING_ELSE"), 1);
  EXPECT_TRUE(log.stats.truncated);
  // The good data is all there.
  for (const auto& s : log.samples) {
    ASSERT_TRUE(s.odometry[0].vx);
    EXPECT_EQ(*s.odometry[0].vx, 0.5);
    EXPECT_EQ(s.range.has_value(), s.utime > 0);
    if (s.range) {
      EXPECT_EQ(*s.range, 2.0);
    }
  }
  const ReplayOutput out = run_replay(log, load_config(std::nullopt), ReplayOptions{});
  EXPECT_EQ(out.estimates.size(), 21u);
}

TEST(Replay, DecodeRejectsWhatTheGeneratedDecoderThrowsOn) {
  trial_meta_t m{};
  m.controller = "random";
  std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  trial_meta_t out;
  EXPECT_TRUE(decode_message(b.data(), b.size(), out));
  b[16] = b[17] = b[18] = b[19] = 0;  // string length 0: lcm-gen's decoder throws
  EXPECT_FALSE(decode_message(b.data(), b.size(), out));
  EXPECT_FALSE(decode_message(b.data(), 3, out));
  EXPECT_FALSE(decode_message(nullptr, 0, out));
}

TEST(EstimatorRunner, SplitsLongIntervalsAndReportsOutages) {
  const LoadedConfig cfg = load_config(std::nullopt);
  EstimatorRunner runner(cfg.config.estimator, cfg.config.ekf, cfg.config.trial.dt, 0.5);
  Input u;
  u << 0.3, -0.2, 0.0, -0.4, 0.5, 0.0;
  runner.advance(0, u, 0.0, 3.0);
  runner.advance(10000, u, 0.0, 3.0);
  EXPECT_EQ(runner.stats().prediction_substeps, 1);
  runner.advance(35000, u, 0.0, std::nullopt);  // 25 ms: 3 sub-steps of <= 10 ms (8333, 8333, 8334 us)
  EXPECT_EQ(runner.stats().prediction_substeps, 4);
  EXPECT_EQ(runner.stats().split_intervals, 1);
  EXPECT_FALSE(estimate_record(runner).update.used);
  EXPECT_FALSE(runner.range_stale());
  runner.advance(600000, u, 0.0, std::nullopt);
  EXPECT_TRUE(runner.range_stale());
  EXPECT_TRUE(runner.outage_started());
  EXPECT_EQ(runner.stats().range_outages, 1);
  runner.advance(610000, u, 0.0, 3.0);
  EXPECT_TRUE(runner.outage_ended());
  EXPECT_TRUE(estimate_record(runner).update.used);
  EXPECT_NEAR(runner.stats().longest_range_gap_s, 0.6, 1e-12);
  EXPECT_THROW(runner.advance(610000, u, 0.0, std::nullopt), std::invalid_argument);

  // A fusion lag counts steps of trial.dt: an interval off that grid is refused, by name.
  const LoadedConfig lagged = load_config_text("estimator:\n  fusion_lag: 0.05\n", "test");
  EstimatorRunner r3(lagged.config.estimator, lagged.config.ekf, lagged.config.trial.dt, 0.5);
  r3.advance(0, u, 0.0, 3.0);
  r3.advance(20000, u, 0.0, 3.0);  // two steps: fine
  try {
    r3.advance(25000, u, 0.0, std::nullopt);
    ADD_FAILURE() << "an off-grid interval with a lag was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fusion_lag"), std::string::npos) << e.what();
  }

  // The split prediction equals predicting the sub-steps by hand.
  auto est = make_estimator(cfg.config.estimator, cfg.config.ekf);
  est->update(range_measurement(3.0, 0.0, cfg.config.ekf));
  est->predict(u, 0.01);
  est->update(range_measurement(3.0, 0.0, cfg.config.ekf));
  EstimatorRunner r2(cfg.config.estimator, cfg.config.ekf, cfg.config.trial.dt, 0.5);
  r2.advance(0, u, 0.0, 3.0);
  r2.advance(10000, u, 0.0, 3.0);
  r2.advance(35000, u, 0.0, std::nullopt);
  for (double dt : {8333 / 1e6, 8333 / 1e6, 8334 / 1e6}) est->predict(u, dt);
  EXPECT_NEAR((est->state() - r2.state()).norm(), 0.0, 1e-15);
}

}  // namespace
}  // namespace obsloc
