// The swarm's flight CSV (docs/flight-csv.md, "M robots"): a simulated swarm exported to CSV
// and replayed gives the trial's estimates bit for bit; the round trip is exact; hand-written
// files with held cells, any column order and unknown columns read as documented; every kind
// of bad input is an error naming the file, line, column and value (or a counted skip).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_csv.hpp"
#include "obsloc/io/swarm_flight_log.hpp"
#include "obsloc/model/rng.hpp"

namespace obsloc {
namespace {

LoadedConfig swarm_config(int robots, const std::string& estimator, double duration) {
  return load_config_text("trial:\n  duration: " + std::to_string(duration) + "\nsim:\n  robots: " +
                              std::to_string(robots) + "\nestimator:\n  swarm: " + estimator + "\n",
                          "test");
}

SwarmFlightLog parse(const std::string& text, bool skip_invalid = false) {
  std::istringstream in(text);
  CsvReadOptions opt;
  opt.skip_invalid = skip_invalid;
  return read_swarm_flight_csv(in, "swarm.csv", opt);
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const FlightLogError& e) {
    return e.what();
  }
  return "";
}

long count(const std::map<std::string, long>& m, const std::string& key) {
  const auto it = m.find(key);
  return it == m.end() ? 0 : it->second;
}

// Equal bits (0.0 and -0.0 differ; so would two NaNs of different payloads).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <typename Matrix>
bool same_bits(const Matrix& a, const Matrix& b) {
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (!same_bits(a.data()[i], b.data()[i])) return false;
  return true;
}

// Every sample of `b` is the one of `a`, bit for bit: odometry, ranges (in order), truth.
void expect_same_samples(const SwarmFlightLog& a, const SwarmFlightLog& b) {
  ASSERT_EQ(a.robots, b.robots);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t n = 0; n < a.samples.size(); ++n) {
    SCOPED_TRACE("sample " + std::to_string(n));
    const SwarmFlightSample& x = a.samples[n];
    const SwarmFlightSample& y = b.samples[n];
    ASSERT_EQ(x.utime, y.utime);
    ASSERT_EQ(x.odometry.size(), y.odometry.size());
    for (std::size_t r = 0; r < x.odometry.size(); ++r) {
      ASSERT_EQ(x.odometry[r].has_value(), y.odometry[r].has_value()) << "robot " << r;
      if (!x.odometry[r]) continue;
      const OdometryRecord& o = *x.odometry[r];
      const OdometryRecord& p = *y.odometry[r];
      EXPECT_EQ(o.utime, p.utime);
      EXPECT_EQ(o.robot, p.robot);
      EXPECT_TRUE(same_bits(o.vx, p.vx) && same_bits(o.vy, p.vy) && same_bits(o.yaw_rate, p.yaw_rate) &&
                  same_bits(o.height, p.height))
          << "robot " << r;
    }
    ASSERT_EQ(x.ranges.size(), y.ranges.size());
    for (std::size_t k = 0; k < x.ranges.size(); ++k) {
      EXPECT_EQ(x.ranges[k].utime, y.ranges[k].utime);
      EXPECT_EQ(x.ranges[k].from_robot, y.ranges[k].from_robot);
      EXPECT_EQ(x.ranges[k].to_robot, y.ranges[k].to_robot);
      EXPECT_TRUE(same_bits(x.ranges[k].range, y.ranges[k].range));
    }
    ASSERT_EQ(x.truth.has_value(), y.truth.has_value());
    if (!x.truth) continue;
    EXPECT_EQ(x.truth->utime, y.truth->utime);
    ASSERT_EQ(x.truth->poses.size(), y.truth->poses.size());
    for (std::size_t r = 0; r < x.truth->poses.size(); ++r) {
      const Pose& p = x.truth->poses[r];
      const Pose& q = y.truth->poses[r];
      EXPECT_TRUE(same_bits(p.x, q.x) && same_bits(p.y, q.y) && same_bits(p.yaw, q.yaw) &&
                  same_bits(p.height, q.height))
          << "pose " << r;
    }
    ASSERT_EQ(x.truth->relative.size(), y.truth->relative.size());
    for (std::size_t k = 0; k < x.truth->relative.size(); ++k)
      EXPECT_TRUE(same_bits(x.truth->relative[k], y.truth->relative[k])) << "follower " << k + 1;
  }
}

void expect_same_estimates(const std::vector<SwarmEstimateRecord>& a, const std::vector<SwarmEstimateRecord>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t n = 0; n < a.size(); ++n) {
    ASSERT_EQ(a[n].utime, b[n].utime);
    ASSERT_EQ(a[n].followers.size(), b[n].followers.size());
    for (std::size_t k = 0; k < a[n].followers.size(); ++k) {
      const FollowerEstimate& e = a[n].followers[k];
      const FollowerEstimate& f = b[n].followers[k];
      ASSERT_TRUE(same_bits(e.x, f.x) && same_bits(e.P, f.P)) << "estimate " << n << ", follower " << e.robot;
      ASSERT_EQ(e.hypotheses, f.hypotheses);
      ASSERT_EQ(e.joined, f.joined);
    }
  }
}

nlohmann::ordered_json without_wall_time(nlohmann::ordered_json j) {
  j.erase("wall_s");
  return j;
}

// The test: a swarm trial, its log exported to CSV and the CSV replayed gives the
// trial's results and the LCM log's replay's estimates bit for bit, for both estimators.
TEST(SwarmCsv, ReplayOfAnExportedCsvEqualsTheInProcessTrial) {
  for (const auto& [robots, kind] : {std::pair<int, const char*>{5, "joint"}, {3, "star"}}) {
    SCOPED_TRACE(std::to_string(robots) + " robots, " + kind);
    const LoadedConfig cfg = swarm_config(robots, kind, 10.0);
    TrialSpec spec;
    spec.seed = 5;
    spec.log_path = testing::TempDir() + "swarm_csv_trial.lcmlog";
    const SwarmTrialResult trial = run_swarm_trial(cfg, spec);
    const SwarmFlightLog lcm = read_swarm_lcm_log(spec.log_path);

    const std::string csv_path = testing::TempDir() + "swarm_csv_trial.csv";
    write_swarm_flight_csv(lcm, csv_path);
    ASSERT_TRUE(is_swarm_flight_csv(csv_path));
    const SwarmFlightLog csv = read_swarm_flight_csv(csv_path);
    EXPECT_EQ(csv.stats.format, "csv");
    EXPECT_EQ(csv.stats.lines, 1001);
    expect_same_samples(lcm, csv);

    const SwarmReplayOutput from_lcm = run_swarm_replay(lcm, cfg, testing::TempDir() + "swarm_csv_r1.lcmlog");
    const SwarmReplayOutput from_csv = run_swarm_replay(csv, cfg, testing::TempDir() + "swarm_csv_r2.lcmlog");
    expect_same_estimates(from_csv.estimates, from_lcm.estimates);
    ASSERT_TRUE(from_csv.result);
    nlohmann::ordered_json replayed = without_wall_time(to_json(*from_csv.result));
    nlohmann::ordered_json flown = without_wall_time(to_json(trial));
    // What only the LCM log's TRIAL_META knows; every number is the trial's.
    EXPECT_EQ(replayed["controller"], "replay");
    for (const char* k : {"controller", "seed", "trial"}) {
      replayed.erase(k);
      flown.erase(k);
    }
    EXPECT_EQ(replayed, flown);
    EXPECT_GT(from_csv.result->ranges, 300);
  }
}

// Random values of every magnitude, sign and gaps: write, read, the same bits.
TEST(SwarmCsv, RoundTripIsExact) {
  Rng rng(17);
  for (const int robots : {3, 8}) {
    SwarmFlightLog log;
    log.source = "generated";
    log.robots = robots;
    std::int64_t utime = 987'654'321;
    for (int n = 0; n < 200; ++n) {
      SwarmFlightSample s;
      utime += 1 + static_cast<std::int64_t>(rng.uniform(0, 40000));
      s.utime = utime;
      s.odometry.resize(static_cast<std::size_t>(robots));
      for (int k = 0; k < robots; ++k) {
        if ((n + k) % 6 == 2) continue;  // this robot has no odometry here
        s.odometry[static_cast<std::size_t>(k)] =
            OdometryRecord{utime, k, rng.uniform(-2, 2) * std::pow(10.0, rng.uniform(-300, 3)), rng.normal(1.0),
                           n % 9 == 4 ? -0.0 : rng.normal(0.01), 1.0 + rng.uniform(0, 1e-9)};
      }
      for (int a = 0; a < robots; ++a)
        for (int b = a + 1; b < robots; ++b)
          if (rng.uniform(0, 1) < 0.1) s.ranges.push_back(RangeRecord{utime, a, b, rng.uniform(0, 20)});
      if (n % 3 != 1) {
        SwarmTruthRecord t;
        t.utime = utime;
        for (int k = 0; k < robots; ++k)
          t.poses.push_back(Pose{rng.normal(3), rng.normal(3), rng.uniform(-30, 30), rng.uniform(0.5, 2)});
        for (int k = 1; k < robots; ++k) t.relative.push_back(relative_state(t.poses[0], t.poses[static_cast<std::size_t>(k)]));
        s.truth = t;
      }
      log.samples.push_back(s);
    }
    log.samples[7].odometry[0]->vx = std::numeric_limits<double>::denorm_min();
    std::ostringstream out;
    write_swarm_flight_csv(log, out);
    const SwarmFlightLog back = parse(out.str());
    expect_same_samples(log, back);
    // The header is the documented one: every pair that ranged, then the poses.
    std::istringstream lines(out.str());
    std::string comment, header;
    std::getline(lines, comment);
    std::getline(lines, header);
    EXPECT_EQ(comment, "# obsloc swarm flight CSV (docs/flight-csv.md), " + std::to_string(robots) +
                           " robots; from generated");
    std::string expected;
    for (const std::string& c : swarm_flight_csv_columns(robots, ranging_pairs(robots, "all"), true))
      expected += (expected.empty() ? "" : ",") + c;
    EXPECT_EQ(header, expected);
  }
}

TEST(SwarmCsv, ColumnsAreTheDocumentedOnes) {
  const auto cols = swarm_flight_csv_columns(3, {RobotPair{0, 1}, RobotPair{1, 2}}, true);
  const std::vector<std::string> expected{"t",   "vx_0", "vy_0", "r_0",  "h_0",       "vx_1",      "vy_1",
                                          "r_1", "h_1",  "vx_2", "vy_2", "r_2",       "h_2",       "range_0_1",
                                          "range_1_2",   "x_0",  "y_0",  "yaw_0",     "z_0",       "x_1",
                                          "y_1", "yaw_1", "z_1", "x_2",  "y_2",       "yaw_2",     "z_2"};
  EXPECT_EQ(cols, expected);
}

// Written by hand: comments, blank lines, CRLF, spaces, columns in any order, an unknown
// column, no r_k / h_k for some robots, empty cells. A robot with every cell empty has no
// odometry at that row; a partly empty one holds its last values; ranges come in pair order.
TEST(SwarmCsv, HandWrittenFileReadsAsDocumented) {
  const std::string text =
      "# recorded 2024-05-01, mocap + UWB\r\n"
      "\r\n"
      "range_1_2, t ,vx_0,vy_0,vx_1,vy_1,h_1,vx_2,vy_2,battery,range_0_1\r\n"
      "3.5,0,0.1,0.2,,,,0.3,0.4,97,2.5\r\n"
      "# a comment between rows\r\n"
      ",0.02,,0.25,0.5,0.6,1.2,,,n/a,\r\n"
      "nan,0.05,0.7,,0.8,,,,,95,NaN\r\n";
  const SwarmFlightLog log = parse(text);
  EXPECT_EQ(log.robots, 3);
  EXPECT_EQ(log.stats.ignored_columns, std::vector<std::string>{"battery"});
  EXPECT_EQ(log.stats.lines, 3);
  ASSERT_EQ(log.samples.size(), 3u);
  const auto& s0 = log.samples[0];
  EXPECT_EQ(s0.utime, 0);
  ASSERT_TRUE(s0.odometry[0] && s0.odometry[2]);
  EXPECT_FALSE(s0.odometry[1]);  // every cell of robot 1 empty
  EXPECT_EQ(s0.odometry[0]->vx, 0.1);
  EXPECT_EQ(s0.odometry[0]->yaw_rate, 0.0);  // no r_0 column
  ASSERT_EQ(s0.ranges.size(), 2u);           // pair order, not column order
  EXPECT_EQ(s0.ranges[0].from_robot, 0);
  EXPECT_EQ(s0.ranges[0].to_robot, 1);
  EXPECT_EQ(s0.ranges[0].range, 2.5);
  EXPECT_EQ(s0.ranges[1].from_robot, 1);
  EXPECT_EQ(s0.ranges[1].range, 3.5);
  const auto& s1 = log.samples[1];
  EXPECT_EQ(s1.utime, 20000);
  ASSERT_TRUE(s1.odometry[0]);
  EXPECT_EQ(s1.odometry[0]->vx, 0.1);  // held
  EXPECT_EQ(s1.odometry[0]->vy, 0.25);
  EXPECT_EQ(s1.odometry[1]->height, 1.2);
  EXPECT_FALSE(s1.odometry[2]);
  EXPECT_TRUE(s1.ranges.empty());
  const auto& s2 = log.samples[2];
  EXPECT_EQ(s2.odometry[1]->vy, 0.6);  // held from the row before
  EXPECT_EQ(s2.odometry[1]->height, 1.2);
  EXPECT_TRUE(s2.ranges.empty());      // NaN: no range
  EXPECT_FALSE(log.has_truth());

  // It replays: no truth, no metrics; one estimate per row.
  const SwarmReplayOutput out = run_swarm_replay(log, swarm_config(3, "joint", 1.0), "");
  EXPECT_EQ(out.estimates.size(), 3u);
  EXPECT_FALSE(out.result);
  EXPECT_EQ(out.report["ranges"].get<long>(), 2);
}

// Ground truth: every robot's pose or none per row; z_k optional (else the robot's h_k);
// the relative truth is computed from the poses; NaN or empty means none at that row.
TEST(SwarmCsv, GroundTruthOfEveryRobotOrNone) {
  const std::string header = "t,vx_0,vy_0,h_0,vx_1,vy_1,h_1,vx_2,vy_2,range_0_2,x_0,y_0,yaw_0,x_1,y_1,yaw_1,z_1,x_2,y_2,yaw_2\n";
  const SwarmFlightLog log = parse(header +
                                   "0,,,,,,,,,,0,0,0,1,0,1.5,1.25,0,2,-1\n"
                                   "0.01,0,0,1,0,0,1.1,0,0,2,0,0,0,1,0,1.5,,0,2,-1\n"
                                   "0.02,0,0,1,0,0,1.1,0,0,2,0,0,0,1,0,nan,,0,2,-1\n"
                                   "0.03,0,0,1,0,0,1.1,0,0,2,,,,,,,,,,\n");
  ASSERT_EQ(log.samples.size(), 4u);
  ASSERT_TRUE(log.samples[0].truth);
  const SwarmTruthRecord& t0 = *log.samples[0].truth;
  ASSERT_EQ(t0.poses.size(), 3u);
  EXPECT_EQ(t0.poses[1].height, 1.25);  // z_1
  EXPECT_EQ(t0.poses[0].height, 0.0);   // no z_0, no h_0 yet
  EXPECT_EQ(t0.poses[2].x, 0.0);
  EXPECT_EQ(t0.poses[2].y, 2.0);
  ASSERT_EQ(t0.relative.size(), 2u);
  EXPECT_EQ(t0.relative[0], relative_state(t0.poses[0], t0.poses[1]));
  EXPECT_EQ(t0.relative[1], relative_state(t0.poses[0], t0.poses[2]));
  ASSERT_TRUE(log.samples[1].truth);
  EXPECT_EQ(log.samples[1].truth->poses[0].height, 1.0);  // h_0
  EXPECT_EQ(log.samples[1].truth->poses[1].height, 1.1);  // empty z_1: h_1
  EXPECT_FALSE(log.samples[2].truth);  // one value NaN: no truth, counted
  EXPECT_FALSE(log.samples[3].truth);  // all empty: no truth, not counted
  EXPECT_EQ(count(log.stats.skipped_values, "incomplete ground truth"), 1);
  ASSERT_FALSE(log.stats.warnings.empty());
  EXPECT_NE(log.stats.warnings[0].find("swarm.csv:4: ground truth incomplete (8 of 9"), std::string::npos)
      << log.stats.warnings[0];
}

TEST(SwarmCsv, StrictErrorsNameFileLineColumnAndValue) {
  const std::string h = "t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,range_1_2\n";
  const std::string ok = "0,0,0,0,0,0,0,1,1\n";
  struct Case {
    std::string text, expect[3];
  };
  const Case cases[] = {
      // values
      {h + ok + "0.01,0,0,nan,0,0,0,1,1\n", {"swarm.csv:3:", "column 'vx_1' (field 4)", "value 'nan': NaN is not allowed"}},
      {h + ok + "0.01,0,0,0,0,0,inf,1,1\n", {"swarm.csv:3:", "column 'vy_2' (field 7)", "value 'inf': infinite value"}},
      {h + "0,0,0,0,0,0,0,1,-1e999\n", {"swarm.csv:2:", "column 'range_1_2' (field 9)", "value '-1e999': infinite value"}},
      {h + "0,0,0,0,0,0,0,-0.5,1\n", {"swarm.csv:2:", "column 'range_0_1' (field 8)", "value '-0.5': negative range"}},
      {h + "0,0,0,0,0,0,0,1,2e5\n", {"swarm.csv:2:", "column 'range_1_2'", "value '2e5': range above 100 km"}},
      {h + "0,0,0,0,0x1,0,0,1,1\n", {"swarm.csv:2:", "column 'vy_1' (field 5)", "value '0x1': not a number"}},
      // time
      {h + ok + "0.02,0,0,0,0,0,0,1,1\n0.01,0,0,0,0,0,0,1,1\n",
       {"swarm.csv:4:", "column 't' (field 1): value '0.01'", "non-monotonic time: not after 0.02 (line 3)"}},
      {h + ok + "0.0000001,0,0,0,0,0,0,1,1\n", {"swarm.csv:3:", "value '0.0000001'", "non-monotonic time: not after 0 (line 2)"}},
      {h + ok + "4000,0,0,0,0,0,0,1,1\n", {"swarm.csv:3:", "value '4000'", "time jump: 4000 s after 0 (line 2)"}},
      {h + ",0,0,0,0,0,0,1,1\n", {"swarm.csv:2:", "column 't'", "missing time"}},
      {h + "-inf,0,0,0,0,0,0,1,1\n", {"swarm.csv:2:", "column 't'", "time must be finite"}},
      {h + "2e12,0,0,0,0,0,0,1,1\n", {"swarm.csv:2:", "column 't'", "time out of range"}},
      // truncated and long lines
      {h + ok + "0.01,0,0,0,0\n", {"swarm.csv:3:", "5 fields, the header has 9", "truncated or malformed line"}},
      {h + ok + "0.01,0,0,0,0,0,0,1,1,7\n", {"swarm.csv:3:", "10 fields, the header has 9", "truncated"}},
      // header: robot indices and pair ids
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,vx_8,vy_8,range_0_1\n" + ok,
       {"swarm.csv:1:", "column 'vx_8' (field 8)", "robot index '8' is not one of 0..7"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_12\n", {"swarm.csv:1:", "column 'range_0_12' (field 8)", "robot index '12'"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_02,vy_2,range_0_1\n", {"swarm.csv:1:", "column 'vx_02'", "robot index '02'"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_2_1\n", {"swarm.csv:1:", "column 'range_2_1' (field 8)", "as 'range_1_2'"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_1_1\n", {"swarm.csv:1:", "column 'range_1_1'", "between two robots"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_4\n", {"swarm.csv:1:", "column 'range_0_4' (field 8)", "robot 4 has no column vx_4"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,h_3,range_0_1\n", {"swarm.csv:1:", "column 'h_3'", "the robots are 0..2"}},
      // header: required, duplicate and grouped columns
      {"t,vx_0,vy_0,vx_1,vx_2,vy_2,range_0_1\n", {"swarm.csv:1:", "required column 'vy_1' is missing", "robots 0..2"}},
      {"t,vx_0,vy_0,vx_2,vy_2,range_0_1\n", {"swarm.csv:1:", "required column 'vx_1' is missing", "header: t,vx_0"}},
      {"vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1\n", {"swarm.csv:1:", "required column 't' is missing", ""}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2\n", {"swarm.csv:1:", "no range column", "range_0_1"}},
      {"t,vx_0,vy_0,vx_1,vy_1,range_0_1\n", {"swarm.csv:1:", "robots 0 and 1 only", "two-robot format"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,vy_1\n", {"swarm.csv:1:", "'vy_1' appears twice", "fields 5 and 9"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,range\n", {"swarm.csv:1:", "column 'range' (field 9)", "two-robot format"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,x_0,y_0,yaw_0,x_1,y_1,yaw_1\n",
       {"swarm.csv:1:", "ground-truth column 'x_2' is missing", "every robot 0..2 or none"}},
      {"t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,z_1\n", {"swarm.csv:1:", "column 'z_1' (field 9)", "without the poses"}},
      {"t,vx_0,,vy_0\n", {"swarm.csv:1:", "header field 3 is empty", ""}},
      // files
      {"# only a comment\n\n", {"swarm.csv", "no header line", ""}},
      {h, {"swarm.csv", "no data rows", ""}},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    ASSERT_FALSE(e.empty()) << "no error for:\n" << c.text;
    for (const auto& x : c.expect) EXPECT_NE(e.find(x), std::string::npos) << "'" << x << "' not in: " << e;
  }
}

TEST(SwarmCsv, SkipInvalidCountsWhatItDrops) {
  const std::string text =
      "t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,range_0_2\n"
      "0,0,0,0,0,0,0,1,1\n"           // ok
      "0.01,nan,0,0,0,0,0,-3,1\n"     // 2 bad cells: vx_0 (held instead), range_0_1
      "0.005,0,0,0,0,0,0,1,1\n"       // time back: row skipped
      "0.02,0,0,0,0,0,0,1,inf\n"      // bad range cell
      "0.03,0,0\n"                    // short row skipped
      "x,0,0,0,0,0,0,1,1\n"           // bad time: row skipped
      "0.04,0.5,0,0,0,0,0,2,2\n";     // ok
  const SwarmFlightLog log = parse(text, true);
  ASSERT_EQ(log.samples.size(), 4u);
  EXPECT_EQ(log.samples[1].utime, 10000);
  EXPECT_EQ(log.samples[1].odometry[0]->vx, 0.0);  // dropped: the held value
  ASSERT_EQ(log.samples[1].ranges.size(), 1u);
  EXPECT_EQ(log.samples[1].ranges[0].to_robot, 2);
  ASSERT_EQ(log.samples[2].ranges.size(), 1u);
  EXPECT_EQ(log.samples[2].ranges[0].to_robot, 1);
  EXPECT_EQ(log.samples[3].odometry[0]->vx, 0.5);
  EXPECT_EQ(count(log.stats.skipped_rows, "non-monotonic time"), 1);
  EXPECT_EQ(count(log.stats.skipped_rows, "wrong field count"), 1);
  EXPECT_EQ(count(log.stats.skipped_rows, "not a number"), 1);
  EXPECT_EQ(count(log.stats.skipped_values, "negative range"), 1);
  EXPECT_EQ(count(log.stats.skipped_values, "infinite value"), 1);
  EXPECT_EQ(count(log.stats.skipped_values, "NaN is not allowed here (leave the cell empty for a missing value)"), 1);
  ASSERT_EQ(log.stats.warnings.size(), 6u);
  EXPECT_NE(log.stats.warnings[0].find("swarm.csv:3: column 'vx_0' (field 2)"), std::string::npos)
      << log.stats.warnings[0];
}

// Which reader a CSV is for: the swarm's has vx_k columns; a pair CSV (even with an extra
// column that looks like a swarm's) stays the pair's and reads unchanged.
TEST(SwarmCsv, TheHeaderTellsASwarmCsvFromAPairCsv) {
  auto is_swarm = [](const std::string& text) {
    std::istringstream in(text);
    return is_swarm_flight_csv(in);
  };
  EXPECT_TRUE(is_swarm("# c\n\nt,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1\n0,0,0,0,0,0,0,1\n"));
  EXPECT_TRUE(is_swarm("t,vx_9\n"));  // then the swarm reader says what is wrong
  EXPECT_FALSE(is_swarm("t,vix,viy,vjx,vjy,range\n0,0,0,0,0,1\n"));
  EXPECT_FALSE(is_swarm("t,vix,viy,vjx,vjy,range,vx_3\n"));
  EXPECT_FALSE(is_swarm("t,range_0_1\n"));
  EXPECT_FALSE(is_swarm("# nothing\n"));
  // A UTF-8 byte-order mark and CR-only line ends (issue 20, item 7), for the reader too.
  const std::string cr = "\xEF\xBB\xBFt,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1\r0,0,0,0,0,0,0,1\r";
  EXPECT_TRUE(is_swarm(cr));
  EXPECT_EQ(parse(cr).samples.size(), 1u);
  EXPECT_FALSE(is_swarm_flight_csv("/nonexistent/swarm.csv"));
  std::istringstream pair("t,vix,viy,vjx,vjy,range,vx_3\n0,1,2,3,4,5,junk\n");
  const FlightLog log = read_flight_csv(pair, "pair.csv");
  ASSERT_EQ(log.samples.size(), 1u);
  EXPECT_EQ(*log.samples[0].range, 5.0);
  EXPECT_EQ(log.stats.ignored_columns, std::vector<std::string>{"vx_3"});
}

TEST(SwarmCsv, TheWriterRefusesWhatTheFormatCannotHold) {
  SwarmFlightLog log;
  log.source = "x.lcm";
  log.robots = 3;
  SwarmFlightSample s;
  s.utime = 10;
  s.odometry.resize(3);
  s.ranges = {RangeRecord{10, 0, 1, 1.0}, RangeRecord{10, 0, 1, 1.5}};
  log.samples.push_back(s);
  const std::string path = testing::TempDir() + "swarm_csv_refused.csv";
  try {
    write_swarm_flight_csv(log, path);
    FAIL() << "no error";
  } catch (const FlightLogError& e) {
    EXPECT_NE(std::string(e.what()).find("x.lcm: two ranges between robots 0 and 1 at utime 10"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(std::ifstream(path).good());
  EXPECT_FALSE(std::ifstream(path + ".part").good());
  log.samples[0].ranges.pop_back();
  log.robots = 2;
  std::ostringstream out;
  EXPECT_THROW(write_swarm_flight_csv(log, out), FlightLogError);
  // No range at all: the one column range_0_1, empty; it reads back.
  log.robots = 3;
  log.samples[0].ranges.clear();
  write_swarm_flight_csv(log, out);
  const SwarmFlightLog back = parse(out.str());
  expect_same_samples(log, back);
}

TEST(SwarmCsv, FileErrorsNameTheFile) {
  try {
    read_swarm_flight_csv("/nonexistent/swarm.csv");
    FAIL() << "no error";
  } catch (const FlightLogError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/swarm.csv: cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace obsloc
