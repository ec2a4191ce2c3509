// Bad LCM messages and CSV rows (issue 7): impossible values (an absurd range, a time far
// ahead of the clock) are dropped or named, never crash or hang a node or a replay.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <cmath>
#include <sstream>

#include <lcm/lcm-cpp.hpp>

#include "obsloc/io/config.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_csv.hpp"
#include "obsloc/app/live_nodes.hpp"
#include "lcm_test_messages.hpp"

namespace obsloc {
namespace {

using test::command_input;
using test::command_message;
using test::odometry_message;
using test::range_message;

using ::testing::HasSubstr;

long at(const std::map<std::string, long>& m, const std::string& k) {
  const auto it = m.find(k);
  return it == m.end() ? 0 : it->second;
}

TEST(BadInputMessages, InvalidReasonNamesImpossibleValues) {
  EXPECT_EQ(invalid_reason(range_message(0, 2.0)), "");
  EXPECT_EQ(invalid_reason(range_message(0, kMaxRange)), "");
  EXPECT_EQ(invalid_reason(range_message(0, 2e5)), "range above 100 km (impossible)");
  EXPECT_EQ(invalid_reason(range_message(0, -1e-9)), "negative range");
  EXPECT_EQ(invalid_reason(range_message(0, NAN)), "non-finite range");
  EXPECT_EQ(invalid_reason(range_message(-1, 1.0)), "negative utime");
  EXPECT_EQ(invalid_reason(odometry_message(0, 0, 0, 0, NAN, 1)), "non-finite yaw rate");
  EXPECT_EQ(invalid_reason(odometry_message(0, 0, 0, 0, 0, -INFINITY)), "non-finite height");
}

class Collect {
 public:
  // The plain-function API, like the nodes (core/app/src/core/io/src/lcm_bus.cpp: GCC's
  // -fsanitize=vptr mis-instruments LCM's pointer-to-member handler calls).
  explicit Collect(lcm::LCM& lcm) { lcm.subscribeFunction("RELATIVE_ESTIMATE", &Collect::on, this); }
  std::vector<relative_estimate_t> got;

 private:
  static void on(const lcm::ReceiveBuffer*, const std::string&, const relative_estimate_t* m,
                 Collect* self) {
    self->got.push_back(*m);
  }
};

TEST(BadInputMessages, EstimatorNodeDropsAnAbsurdRangeAndSurvivesATimeFarAhead) {
  const LoadedConfig cfg = load_config_text("trial:\n  duration: 10\n", "test");
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  ASSERT_TRUE(lcm.good());
  Collect rec(lcm);
  std::vector<std::string> lines;
  EstimatorNodeOptions opt;
  opt.log = [&](const std::string& s) { lines.push_back(s); };
  EstimatorNode est(bus, cfg.config, opt);
  auto step = [&](std::int64_t u, double range) {
    const odometry_t oi = odometry_message(u, 0, 0.5, 0.1, 0, 1);
    const odometry_t oj = odometry_message(u, 1, -0.3, 0.4, 0, 1);
    const range_t r = range_message(u, range);
    lcm.publish("ODOMETRY_I", &oi);
    lcm.publish("ODOMETRY_J", &oj);
    lcm.publish("RANGE", &r);
    bus.handle_pending();
  };
  step(0, 2.0);
  step(10000, 2.0);
  ASSERT_EQ(rec.got.size(), 2u);
  const range_t absurd = range_message(20000, 1e9);
  lcm.publish("RANGE", &absurd);
  bus.handle_pending();
  EXPECT_EQ(at(est.counts().invalid, "RANGE"), 1);
  step(20000, 2.0);
  ASSERT_EQ(rec.got.size(), 3u);
  EXPECT_TRUE(rec.got.back().range_used);

  // A time 30 years ahead (a corrupt or jumped clock): predicting through it in 10-ms
  // sub-steps would take days; once the next messages confirm it, the node starts a fresh
  // filter there instead (the first step on the new clock confirms it and is dropped).
  const std::int64_t far = 30000 + 1'000'000'000'000'000;
  step(far, 2.0);
  step(far + 10000, 2.0);
  EXPECT_EQ(est.report()["clock_resets"].get<long>(), 1);
  ASSERT_EQ(rec.got.size(), 4u);
  EXPECT_EQ(rec.got.back().utime, far + 10000);
  EXPECT_TRUE(std::isfinite(rec.got.back().x));
  bool said = false;
  for (const auto& l : lines) said = said || l.find("clock jumped ahead") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(BadInputMessages, EstimatorRunnerRefusesToPredictThroughHours) {
  // One EKF, not the bank's 64: the hour allowed is 360000 predictions (minutes under ASan).
  const LoadedConfig cfg = load_config_text(std::string("estimator:\n  kind: single\n"), "test");
  EstimatorRunner runner(cfg.config.estimator, cfg.config.ekf, cfg.config.trial.dt);
  const Input u = Input::Zero();
  runner.advance(0, u, 0.0, 2.0);
  runner.advance(kMaxPredictionIntervalUs, u, 0.0, 2.0);  // one hour: allowed
  try {
    runner.advance(kMaxPredictionIntervalUs * 3, u, 0.0, 2.0);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("7200 s after the previous"));
  }
}

std::string csv_error(const std::string& text, bool skip = false, FlightLog* out = nullptr) {
  std::istringstream in(text);
  CsvReadOptions o;
  o.skip_invalid = skip;
  try {
    FlightLog log = read_flight_csv(in, "f.csv", o);
    if (out) *out = log;
  } catch (const FlightLogError& e) {
    return e.what();
  }
  return "";
}

TEST(BadInputMessages, CsvAbsurdRangeTimeJumpBinaryAndEmptyFiles) {
  const std::string h = "t,vix,viy,vjx,vjy,range\n";
  EXPECT_THAT(csv_error(h + "0,0,0,0,0,1\n0.01,0,0,0,0,2e5\n"),
              HasSubstr("f.csv:3: column 'range' (field 6): value '2e5': range above 100 km"));
  EXPECT_THAT(csv_error(h + "0,0,0,0,0,1\n1e9,0,0,0,0,1\n"),
              HasSubstr("f.csv:3: column 't' (field 1): value '1e9': time jump: 1000000000 s after 0 "
                        "(line 2), more than 3600 s"));
  FlightLog lenient;
  EXPECT_EQ(csv_error(h + "0,0,0,0,0,1\n1e9,0,0,0,0,1\n0.01,0,0,0,0,2e5\n", true, &lenient), "");
  EXPECT_EQ(lenient.samples.size(), 2u);
  EXPECT_EQ(at(lenient.stats.skipped_rows, "time jump"), 1);
  EXPECT_EQ(at(lenient.stats.skipped_values, "range above 100 km (impossible)"), 1);
  EXPECT_THAT(csv_error(""), HasSubstr("f.csv: empty file (neither an LCM log nor a flight CSV)"));
  EXPECT_THAT(csv_error("\n  \n"), HasSubstr("f.csv: no header line (2 lines, all blank or comments)"));
  EXPECT_THAT(csv_error(h), HasSubstr("f.csv: no data rows"));
  EXPECT_THAT(csv_error(std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16) + "\n"),
              HasSubstr("f.csv:1: required column 't' is missing"));
  // Extra columns are ignored; a non-numeric cell in one of them is never parsed.
  FlightLog extra;
  EXPECT_EQ(csv_error("t,vix,viy,vjx,vjy,range,battery\n0,0,0,0,0,1,low\n", false, &extra), "");
  EXPECT_EQ(extra.stats.ignored_columns, std::vector<std::string>{"battery"});
}

// Issue 20, item 4: the swarm's CSV reader has the pair's line cap and quotes bytes escaped;
// is_swarm_flight_csv says "no" to such a file instead of throwing without a file name.
TEST(BadInputMessages, SwarmCsvLineCapAndEscapedBytes) {
  const std::string h = "t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1\n";
  const std::string row = "0,0,0,0,0,0,0,1\n";
  auto swarm_error = [](const std::string& text) -> std::string {
    std::istringstream in(text);
    try {
      read_swarm_flight_csv(in, "swarm.csv");
    } catch (const FlightLogError& e) {
      return e.what();
    }
    return "";
  };
  const std::string nul(200000, '\0');
  EXPECT_THAT(swarm_error(h + row + nul),
              HasSubstr("swarm.csv:3: line longer than 65536 bytes (a flight CSV row is at most a few "
                        "KB): not a flight CSV row; it starts '\\x00\\x00"));
  EXPECT_LT(swarm_error(h + row + nul).size(), 300u);
  {
    std::istringstream in(nul);
    EXPECT_FALSE(is_swarm_flight_csv(in));
  }
  EXPECT_THAT(swarm_error(h + std::string("0,0,\x01\x80\r", 7) + "0,0,0,0,1\n"),
              HasSubstr("swarm.csv:2: 3 fields, the header has 8"));
  EXPECT_THAT(swarm_error(h + std::string("0,0,\x01\x80,0,0,0,0,1\n", 17)),
              HasSubstr("swarm.csv:2: column 'vy_0' (field 3): value '\\x01\\x80': not a number"));
  EXPECT_THAT(swarm_error(std::string("\xff\xfe,vx_0\n0,1\n", 12)),
              HasSubstr("swarm.csv:1: required column 't' is missing (header: \\xFF\\xFE,vx_0)"));
}

}  // namespace
}  // namespace obsloc
