// Replay's outputs for people (docs/replay.md): estimates.csv (written atomically), the
// long-recording metrics (lock-on, time inside, RMSE, NEES against its chi-square band,
// range gaps), the plausibility warnings on the input, and the seed metrics.json reports.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "obsloc/app/plausibility.hpp"
#include "obsloc/app/recording_metrics.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/io/estimates_csv.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/model/angles.hpp"

namespace obsloc {
namespace {

namespace fs = std::filesystem;

std::string temp_path(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / "obsloc_test_replay_outputs";
  fs::create_directories(dir);
  return (dir / name).string();
}

FlightLog sim_log(const std::string& name, std::uint64_t seed, double duration, const std::string& extra = "") {
  const LoadedConfig cfg =
      load_config_text("trial:\n  duration: " + std::to_string(duration) + "\n" + extra, "test");
  TrialSpec spec;
  spec.controller = "random";
  spec.seed = seed;
  spec.log_path = temp_path(name);
  run_trial(cfg, spec);
  return read_lcm_flight_log(spec.log_path);
}

// --- chi-square band ------------------------------------------------------------------------

TEST(ChiSquare, QuantilesInvertTheCdfAndMatchPublishedTables) {
  for (int dof : {1, 3}) {
    for (double p : {0.001, 0.025, 0.5, 0.95, 0.975, 0.999}) {
      const double q = chi_square_quantile(p, dof);
      EXPECT_NEAR(chi_square_cdf(q, dof), p, 1e-10) << dof << " dof, p " << p;
    }
  }
  // Tables (e.g. NIST/SEMATECH e-Handbook, 1.3.6.7.4): 3 dof 0.216 (2.5 %), 7.815 (95 %),
  // 9.348 (97.5 %); 1 dof 3.841 (95 %), 5.024 (97.5 %).
  EXPECT_NEAR(chi_square_quantile(0.025, 3), 0.216, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.95, 3), 7.815, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.975, 3), 9.348, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.95, 1), 3.841, 5e-4);
  EXPECT_NEAR(chi_square_quantile(0.975, 1), 5.024, 5e-4);
  // The 3-dof CDF is the chi(3) (Maxwell) distribution's: its mean 3 splits it as tables do.
  EXPECT_NEAR(chi_square_cdf(3.0, 3), 0.608375, 1e-6);
  const ChiSquareBand b = chi_square_band_95(3);
  EXPECT_EQ(b.dof, 3);
  EXPECT_LT(b.lower, 3.0);
  EXPECT_GT(b.upper, 3.0);
  EXPECT_THROW(chi_square_quantile(1.0, 3), std::invalid_argument);
  EXPECT_THROW(chi_square_quantile(0.5, 2), std::invalid_argument);
}

// --- long-recording metrics on rows made by hand ---------------------------------------------

// Rows every 0.1 s for `seconds`; the error of each given by err(t); P the identity.
std::vector<EstimateRow> rows_with(double seconds, const std::function<State(double)>& err) {
  std::vector<EstimateRow> rows;
  for (int k = 0; k * 0.1 <= seconds + 1e-9; ++k) {
    EstimateRow r;
    r.t = k * 0.1;
    r.utime = static_cast<std::int64_t>(k) * 100000;
    r.P = Covariance::Identity();
    r.x = err(r.t);
    set_truth(r, State::Zero());
    if (k % 2 == 0) {  // a range every 0.2 s
      r.range = 3.0;
      r.update.used = true;
      r.update.nis = 1.0;
    }
    rows.push_back(r);
  }
  return rows;
}

TEST(RecordingMetrics, LockOnIsTheStartOfTheFirstTenSecondsInside) {
  // Outside until 5 s, inside 5..14 s (9 s: not yet), outside at 14..15 s, inside from 15 s
  // to the end except 40..42 s.
  const auto err = [](double t) {
    const bool out = t < 5.0 - 1e-9 || (t > 14.0 - 1e-9 && t < 15.0 - 1e-9) ||
                     (t > 40.0 - 1e-9 && t < 42.0 - 1e-9);
    return State(out ? 1.0 : 0.1, 0.0, 0.0);
  };
  const RecordingMetrics m = recording_metrics(rows_with(60.0, err), MetricsParams{});
  ASSERT_TRUE(m.truth);
  ASSERT_TRUE(m.lock_on_s);
  EXPECT_NEAR(*m.lock_on_s, 15.0, 1e-9);
  ASSERT_TRUE(m.inside_after_lock_on);
  EXPECT_NEAR(*m.inside_after_lock_on, (45.0 - 2.0) / 45.0, 1e-9);  // 2 s out of 45 after it
  // RMSE: whole run (x error 1 for 5 + 1 + 2 s of 60, else 0.1), after lock-on (2 s of 45).
  EXPECT_NEAR(m.rmse_all.x, std::sqrt((80.0 * 1.0 + 521.0 * 0.01) / 601.0), 1e-9);
  ASSERT_TRUE(m.rmse_after_lock_on);
  EXPECT_NEAR(m.rmse_after_lock_on->x, std::sqrt((20.0 * 1.0 + 431.0 * 0.01) / 451.0), 1e-9);
  EXPECT_DOUBLE_EQ(m.rmse_all.position, m.rmse_all.x);  // y error 0
  // NEES with P = I is |e|^2: 1 or 0.01; the band [0.216, 9.35] holds only the 1s.
  EXPECT_NEAR(m.nees_all.mean, (80.0 * 1.0 + 521.0 * 0.01) / 601.0, 1e-12);
  EXPECT_NEAR(m.nees_all.inside_95, 80.0 / 601.0, 1e-12);
  EXPECT_EQ(m.nees_all.samples, 601);
  EXPECT_NEAR(m.nees_after_lock_on->inside_95, 20.0 / 451.0, 1e-12);
  EXPECT_NEAR(m.duration_s, 60.0, 1e-9);
  EXPECT_NEAR(m.longest_range_gap_s, 0.2, 1e-12);
  EXPECT_EQ(m.ranges, 301);
  EXPECT_DOUBLE_EQ(m.nis.mean, 1.0);
}

TEST(RecordingMetrics, NeverInsideForTenSecondsHasNoLockOn) {
  // Inside 9.5 s out of every 10: never 10 s at a stretch.
  const auto err = [](double t) { return State(0.0, 0.0, std::fmod(t, 10.0) > 9.45 ? 0.5 : 0.0); };
  const RecordingMetrics m = recording_metrics(rows_with(100.0, err), MetricsParams{});
  EXPECT_FALSE(m.lock_on_s);
  EXPECT_FALSE(m.inside_after_lock_on);
  EXPECT_FALSE(m.rmse_after_lock_on);
  EXPECT_GT(m.rmse_all.psi, 0.0);
  EXPECT_EQ(m.rmse_all.position, 0.0);
  const auto j = to_json(m);
  EXPECT_TRUE(j["lock_on_s"].is_null());
  EXPECT_TRUE(j["rmse"]["after_lock_on"].is_null());
}

TEST(RecordingMetrics, RangeGapsCountFromTheStartAndToTheEnd) {
  std::vector<EstimateRow> rows = rows_with(30.0, [](double) { return State::Zero(); });
  for (auto& r : rows) r.range.reset();
  rows[50].range = 2.0;  // t = 5 s
  rows[60].range = 2.0;  // t = 6 s
  RecordingMetrics m = recording_metrics(rows, MetricsParams{});
  EXPECT_NEAR(m.longest_range_gap_s, 24.0, 1e-9);  // 6 s to the end
  rows[300].range = 2.0;
  m = recording_metrics(rows, MetricsParams{});
  EXPECT_NEAR(m.longest_range_gap_s, 24.0, 1e-9);  // 6 s to 30 s between ranges
  rows[250].range = 2.0;
  m = recording_metrics(rows, MetricsParams{});
  EXPECT_NEAR(m.longest_range_gap_s, 19.0, 1e-9);
  // No truth: no truth figures, the range ones still.
  for (auto& r : rows) r.truth.reset();
  m = recording_metrics(rows, MetricsParams{});
  EXPECT_FALSE(m.truth);
  EXPECT_FALSE(to_json(m).contains("lock_on_s"));
  EXPECT_EQ(m.ranges, 4);
}

TEST(RecordingMetrics, NeesIsTheQuadraticFormOfTheCovariance) {
  EstimateRow r;
  r.x = State(1.0, -2.0, 3.0);
  r.P << 2.0, 0.5, 0.0, 0.5, 1.0, 0.1, 0.0, 0.1, 0.5;
  set_truth(r, State(0.5, -1.0, -3.0));
  const State e(0.5, -1.0, 6.0 - 2.0 * 3.14159265358979323846);  // psi wrapped
  EXPECT_NEAR(r.error[2], e[2], 1e-12);
  ASSERT_TRUE(r.nees);
  EXPECT_NEAR(*r.nees, e.dot(r.P.inverse() * e), 1e-12);
  r.P = Covariance::Zero();
  set_truth(r, State::Zero());
  EXPECT_FALSE(r.nees);  // not positive definite: no NEES
}

// --- estimates.csv --------------------------------------------------------------------------

TEST(EstimatesCsv, ReplayWritesOneRowPerSampleWithTruthAndNees) {
  const FlightLog log = sim_log("outputs_sim.lcm", 3, 6.0, "sim:\n  range_period_steps: 4\n");
  const LoadedConfig cfg = replay_config(log, std::nullopt);
  const ReplayOutput out = run_replay(log, cfg, ReplayOptions{});
  ASSERT_EQ(out.rows.size(), log.samples.size());
  const std::string path = temp_path("estimates.csv");
  write_estimates_csv(path, out.rows, false, log.source);
  EXPECT_FALSE(fs::exists(path + ".part"));

  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("# obsloc replay estimates", 0), 0u);
  std::getline(in, line);
  const auto cols = estimates_csv_columns(false, true);
  std::string header;
  for (std::size_t k = 0; k < cols.size(); ++k) header += (k ? "," : "") + cols[k];
  EXPECT_EQ(line, header);
  long rows = 0, with_range = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    ASSERT_EQ(cells.size(), cols.size()) << line;
    const EstimateRow& r = out.rows[static_cast<std::size_t>(rows)];
    const EstimateRecord& e = out.estimates[static_cast<std::size_t>(rows)];
    // Every number reads back to the same double.
    EXPECT_EQ(std::stoll(cells[1]), e.utime);
    EXPECT_EQ(std::stod(cells[2]), e.x[0]);
    EXPECT_EQ(std::stod(cells[9]), e.P(1, 2));
    EXPECT_EQ(std::stod(cells[0]), r.t);
    const FlightSample& s = log.samples[static_cast<std::size_t>(rows)];
    EXPECT_EQ(cells[12].empty(), !s.range.has_value());
    if (s.range) {
      ++with_range;
      EXPECT_EQ(std::stod(cells[12]), *s.range);
      EXPECT_EQ(cells[13], e.update.used ? "1" : "0");
    }
    ASSERT_TRUE(s.truth);
    EXPECT_EQ(std::stod(cells[18]), s.truth->relative[0]);
    EXPECT_EQ(std::stod(cells[21]), e.x[0] - s.truth->relative[0]);
    ASSERT_TRUE(r.nees);
    EXPECT_EQ(std::stod(cells[24]), *r.nees);
    ++rows;
  }
  EXPECT_EQ(rows, static_cast<long>(log.samples.size()));
  EXPECT_EQ(with_range, 150);  // every 4th step of 600, not at t = 0
  // The metrics judge the same rows: the trial's last 5 s are inside after its convergence.
  ASSERT_TRUE(out.result);
  ASSERT_TRUE(out.recording.truth);
  EXPECT_EQ(out.recording.truth_samples, static_cast<long>(log.samples.size()));
  EXPECT_EQ(out.recording.ranges, 150);
}

TEST(EstimatesCsv, AFailedWriteNamesThePathAndLeavesNoFile) {
  const std::string dir = temp_path("no_such_dir");
  const std::string path = dir + "/estimates.csv";
  try {
    write_estimates_csv(path, {}, false, "x");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": cannot open " + path + ".part for writing"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  // A writer that throws half-way: its exception comes through, neither file nor .part stays.
  const std::string half = temp_path("half.csv");
  EXPECT_THROW(write_file_atomically(half,
                                     [](std::ostream& out) {
                                       out << "half";
                                       throw std::invalid_argument("stop");
                                     }),
               std::invalid_argument);
  EXPECT_FALSE(fs::exists(half));
  EXPECT_FALSE(fs::exists(half + ".part"));
  write_file_atomically(temp_path("whole.txt"), "abc\n");
  std::ifstream in(temp_path("whole.txt"));
  std::string s;
  std::getline(in, s);
  EXPECT_EQ(s, "abc");
}

TEST(EstimatesCsv, ASwarmReplayHasOneRowPerFollowerAndItsMetrics) {
  const LoadedConfig cfg = load_config_text(
      "trial:\n  duration: 4.0\nsim:\n  robots: 3\nestimator:\n  swarm: joint\n", "test");
  TrialSpec spec;
  spec.seed = 2;
  spec.log_path = temp_path("swarm_outputs.lcm");
  run_swarm_trial(cfg, spec);
  const SwarmFlightLog log = read_swarm_lcm_log(spec.log_path);
  const SwarmReplayOutput out = run_swarm_replay(log, cfg, "");
  ASSERT_EQ(out.rows.size(), 2 * log.samples.size());
  ASSERT_EQ(out.recording.size(), 2u);
  long ranges_0k = 0, other = 0;
  for (std::size_t n = 0; n < log.samples.size(); ++n) {
    for (int k = 1; k <= 2; ++k) {
      const EstimateRow& r = out.rows[2 * n + static_cast<std::size_t>(k - 1)];
      EXPECT_EQ(r.follower, k);
      EXPECT_EQ(r.utime, log.samples[n].utime);
      const FollowerEstimate& f = out.estimates[n].followers[static_cast<std::size_t>(k - 1)];
      EXPECT_EQ(r.x, f.x);
      ranges_0k += r.range ? 1 : 0;
      other += r.other_ranges;
    }
    for (const RangeRecord& rr : log.samples[n].ranges) {
      if (rr.from_robot == 0) {
        EXPECT_TRUE(out.rows[2 * n + static_cast<std::size_t>(rr.to_robot - 1)].range);
      }
    }
  }
  long in_log_0k = 0, in_log_12 = 0;
  for (const auto& s : log.samples)
    for (const RangeRecord& rr : s.ranges) (rr.from_robot == 0 ? in_log_0k : in_log_12) += 1;
  EXPECT_EQ(ranges_0k, in_log_0k);
  EXPECT_EQ(other, 2 * in_log_12);  // a 1-2 range counts for both followers
  EXPECT_EQ(out.recording[0].ranges + out.recording[1].ranges, in_log_0k);
  EXPECT_TRUE(out.recording[0].truth);
  ASSERT_TRUE(out.report["recording"].is_array());
  EXPECT_EQ(out.report["recording"][1]["follower"], 2);
  const std::string path = temp_path("swarm_estimates.csv");
  write_estimates_csv(path, out.rows, true, log.source);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::getline(in, line);
  EXPECT_EQ(line.rfind("t,utime,follower,x,", 0), 0u) << line;
}

// --- the seed metrics.json reports -----------------------------------------------------------

TEST(ReplaySeed, MetricsSayTheSeedOfTheReplaysTrialMeta) {
  const FlightLog lcm = sim_log("seed_sim.lcm", 7, 2.0);
  const LoadedConfig cfg = replay_config(lcm, std::nullopt);
  ReplayOptions opt;
  opt.seed = 3;
  opt.log_path = temp_path("seed_replay.lcm");
  // An LCM log's TRIAL_META seed, in metrics and in replay.lcm alike.
  ReplayOutput out = run_replay(lcm, cfg, opt);
  ASSERT_TRUE(out.result);
  EXPECT_EQ(out.result->seed, 7u);
  EXPECT_EQ(read_lcm_flight_log(opt.log_path).meta->seed, 7);
  // A CSV has none: the replay's own (--seed), not 0 beside a TRIAL_META saying another.
  std::stringstream csv;
  write_flight_csv(lcm, csv);
  const FlightLog from_csv = read_flight_csv(csv, "seed.csv");
  out = run_replay(from_csv, cfg, opt);
  ASSERT_TRUE(out.result);
  EXPECT_EQ(out.result->seed, 3u);
  EXPECT_EQ(read_lcm_flight_log(opt.log_path).meta->seed, 3);
  EXPECT_EQ(out.report["seed"]["value"], 3);
}

// --- plausibility warnings ------------------------------------------------------------------

std::vector<PlausibilityWarning> warnings_of(const FlightLog& log) {
  return check_plausibility(plausibility_input(log), 0.1);
}

TEST(Plausibility, MetresWarnNothingMillimetresWarnOnceEach) {
  // 4 Hz ranges with dropout bursts, 30 s: what a real recording looks like.
  FlightLog log = sim_log("plaus_sim.lcm", 4, 30.0,
                          "sim:\n  range_period_steps: 25\nfaults:\n  dropout_burst_rate: 0.2\n"
                          "  dropout_burst_duration: 2.0\n");
  std::stringstream csv;
  write_flight_csv(log, csv);
  FlightLog m = read_flight_csv(csv, "flight.csv");
  EXPECT_TRUE(warnings_of(m).empty()) << warnings_of(m).front().message;
  EXPECT_TRUE(warnings_of(log).empty());

  FlightLog mm = m;
  for (auto& s : mm.samples)
    if (s.range) *s.range *= 1000.0;
  const auto w = warnings_of(mm);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].check, "range_median");
  EXPECT_EQ(w[0].column, "range");
  EXPECT_NE(w[0].message.find("column 'range': median "), std::string::npos) << w[0].message;
  EXPECT_NE(w[0].message.find("(> 100 m): millimetres?"), std::string::npos) << w[0].message;
  EXPECT_EQ(w[1].check, "range_rate");
  EXPECT_NE(w[1].message.find("faster than the recorded velocities allow"), std::string::npos);

  // Centimetres: the median says so too.
  FlightLog cm = m;
  for (auto& s : cm.samples)
    if (s.range) *s.range *= 100.0;
  const auto wc = warnings_of(cm);
  ASSERT_FALSE(wc.empty());
  EXPECT_NE(wc[0].message.find("centimetres?"), std::string::npos) << wc[0].message;

  // An LCM log names the channel's field.
  FlightLog lcm_mm = log;
  for (auto& s : lcm_mm.samples)
    if (s.range) *s.range *= 1000.0;
  EXPECT_EQ(warnings_of(lcm_mm)[0].message.rfind("field 'RANGE.range': median", 0), 0u);
}

TEST(Plausibility, VelocitiesInMillimetresPerSecondWarnPerColumn) {
  const FlightLog log = sim_log("plaus_v.lcm", 5, 5.0);
  std::stringstream csv;
  write_flight_csv(log, csv);
  FlightLog mms = read_flight_csv(csv, "v.csv");
  for (auto& s : mms.samples) {
    if (s.odometry[1].vx) *s.odometry[1].vx *= 1000.0;
    if (s.odometry[1].vy) *s.odometry[1].vy *= 1000.0;
  }
  const auto w = warnings_of(mms);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].column, "vjx");
  EXPECT_EQ(w[1].column, "vjy");
  EXPECT_NE(w[0].message.find("values above 20 m/s (largest |value| "), std::string::npos) << w[0].message;
  EXPECT_NE(w[0].message.find("mm/s?"), std::string::npos);
}

// A robot turning at 0.5 rad/s, its yaw rate recorded in degrees per second (or with a gyro
// scale of 1.6, which is not degrees).
FlightLog turning_log(double rate_factor, bool with_truth) {
  FlightLog log;
  log.source = "turn.csv";
  log.stats.format = "csv";
  for (int k = 0; k <= 400; ++k) {
    FlightSample s;
    s.utime = static_cast<std::int64_t>(k) * 50000;  // 20 Hz, 20 s
    const double t = k * 0.05;
    for (int r = 0; r < 2; ++r) {
      s.odometry[r].vx = 0.5;
      s.odometry[r].vy = 0.0;
      s.odometry[r].yaw_rate = r == 1 ? 0.5 * rate_factor : 0.0;
    }
    s.range = 3.0;
    if (with_truth) {
      TruthSample truth;
      truth.has_poses = true;
      truth.pose_i = Pose{0.5 * t, 0.0, 0.0, 0.0};
      truth.pose_j = Pose{0.0, 3.0, wrap_angle(0.5 * t), 0.0};
      s.truth = truth;
    }
    log.samples.push_back(s);
  }
  return log;
}

TEST(Plausibility, YawRatesInDegreesWarnByTruthOrBySize) {
  auto w = warnings_of(turning_log(180.0 / 3.14159265358979323846, true));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].check, "yaw_rate_vs_truth");
  EXPECT_EQ(w[0].column, "rj");
  EXPECT_NE(w[0].message.find("degrees per second?"), std::string::npos) << w[0].message;
  w = warnings_of(turning_log(180.0 / 3.14159265358979323846, false));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].check, "yaw_rate_magnitude");
  EXPECT_NE(w[0].message.find("column 'rj': 99th percentile of |value| 28.65"), std::string::npos)
      << w[0].message;
  // Radians, or a gyro 60 % off, are not degrees.
  EXPECT_TRUE(warnings_of(turning_log(1.0, true)).empty());
  EXPECT_TRUE(warnings_of(turning_log(1.6, true)).empty());
  EXPECT_TRUE(warnings_of(turning_log(1.6, false)).empty());
}

TEST(Plausibility, SwarmColumnsAreNamedAsTheSwarmCsvNamesThem) {
  const LoadedConfig cfg = load_config_text("trial:\n  duration: 3.0\nsim:\n  robots: 3\n", "test");
  TrialSpec spec;
  spec.seed = 1;
  spec.log_path = temp_path("plaus_swarm.lcm");
  run_swarm_trial(cfg, spec);
  SwarmFlightLog log = read_swarm_lcm_log(spec.log_path);
  EXPECT_TRUE(check_plausibility(plausibility_input(log), 0.1).empty());
  for (auto& s : log.samples)
    for (auto& r : s.ranges)
      if (r.from_robot == 1 && r.to_robot == 2) r.range *= 1000.0;
  log.stats.format = "csv";
  const auto w = check_plausibility(plausibility_input(log), 0.1);
  ASSERT_FALSE(w.empty());
  EXPECT_EQ(w[0].column, "range_1_2");
  EXPECT_EQ(w[0].message.rfind("column 'range_1_2': median", 0), 0u) << w[0].message;
  // A column map's names: the input's own.
  const auto named = check_plausibility(
      plausibility_input(log, [](const std::string& f) { return "uwb " + f; }), 0.1);
  EXPECT_EQ(named[0].column, "uwb range_1_2");
}

}  // namespace
}  // namespace obsloc
