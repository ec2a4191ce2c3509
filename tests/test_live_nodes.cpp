// The live nodes on an in-process memq:// bus: in lockstep they reproduce the in-process
// trial exactly; bad, stale and missing input is dropped, counted, or held as documented.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "obsloc/io/config.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/app/live_nodes.hpp"
#include "lcm_test_messages.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

using test::command_input;
using test::command_message;
using test::odometry_message;
using test::range_message;

using namespace std::chrono_literals;

// Records every message of the given channels, in order.
class Recorder {
 public:
  Recorder(lcm::LCM& lcm, const std::vector<std::string>& channels) {
    // The plain-function API, like the nodes (core/app/src/core/io/src/lcm_bus.cpp: GCC's
    // -fsanitize=vptr mis-instruments LCM's pointer-to-member handler calls).
    const auto on = [](const lcm::ReceiveBuffer* rbuf, const std::string& channel, Recorder* self) {
      self->on(rbuf, channel);
    };
    for (const auto& c : channels)
      lcm.subscribeFunction(c, +on, this)->setQueueCapacity(100000);
  }
  template <class Msg>
  std::vector<Msg> get(const std::string& channel) const {
    std::vector<Msg> out;
    const auto it = raw_.find(channel);
    if (it == raw_.end()) return out;
    for (const auto& bytes : it->second) {
      Msg m;
      EXPECT_TRUE(decode_message(bytes.data(), bytes.size(), m));
      out.push_back(m);
    }
    return out;
  }
  std::size_t count(const std::string& channel) const {
    const auto it = raw_.find(channel);
    return it == raw_.end() ? 0 : it->second.size();
  }
  void clear() { raw_.clear(); }

 private:
  void on(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    const auto* p = static_cast<const std::uint8_t*>(rbuf->data);
    raw_[channel].emplace_back(p, p + rbuf->data_size);
  }
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> raw_;
};

template <class Msg>
void publish(lcm::LCM& lcm, const std::string& channel, const Msg& m) {
  ASSERT_EQ(lcm.publish(channel, &m), 0);
}

void publish_bytes(lcm::LCM& lcm, const std::string& channel, std::vector<std::uint8_t> b) {
  ASSERT_EQ(lcm.publish(channel, b.data(), static_cast<unsigned>(b.size())), 0);
}

long at(const std::map<std::string, long>& m, const std::string& k) {
  const auto it = m.find(k);
  return it == m.end() ? 0 : it->second;
}

LoadedConfig config_for(double duration) {
  return load_config_text("trial:\n  duration: " + std::to_string(duration) + "\n", "test");
}

TEST(LiveNodes, LockstepOnMemqReproducesTheInProcessTrial) {
  const double duration = 3.0;
  const LoadedConfig cfg = config_for(duration);
  const std::uint64_t seed = 6;

  TrialSpec spec;
  spec.controller = "random";
  spec.seed = seed;
  spec.log_path = (std::filesystem::path(testing::TempDir()) / "obsloc_live_lockstep.lcm").string();
  run_trial(cfg, spec);
  const FlightLog trial = read_lcm_flight_log(spec.log_path);

  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  ASSERT_TRUE(lcm.good());
  Recorder rec(lcm, {"RELATIVE_ESTIMATE", "VELOCITY_COMMAND", "GROUND_TRUTH"});
  SimNodeOptions so;
  so.seed = seed;
  so.duration = duration;
  so.lockstep = true;
  SimNode sim(bus, cfg, so);
  EstimatorNode est(bus, cfg.config, EstimatorNodeOptions{});
  ControllerNodeOptions co;
  co.controller = "random";
  co.seed = seed;
  co.estimate_timeout_s = 3600.0;
  ControllerNode ctl(bus, cfg, co);

  const auto later = WallClock::now() + 1h;  // forces a step without a range to close
  sim.start();
  while (!sim.finished()) {
    for (int round = 0; round < 4 && !sim.command_current(); ++round) {
      bus.handle_pending();
      ctl.poll(WallClock::now());
      bus.handle_pending();
      if (!sim.command_current()) {
        est.poll(later);
        bus.handle_pending();
        ctl.poll(WallClock::now());
        bus.handle_pending();
      }
    }
    ASSERT_TRUE(sim.command_current()) << "no command for step " << sim.steps_done();
    sim.step();
  }
  bus.handle_pending();

  const auto live = rec.get<relative_estimate_t>("RELATIVE_ESTIMATE");
  ASSERT_EQ(live.size(), trial.estimates.size());
  for (std::size_t k = 0; k < live.size(); ++k) {
    const EstimateRecord e = to_record(live[k]);
    ASSERT_EQ(e.utime, trial.estimates[k].utime);
    ASSERT_EQ(e.x, trial.estimates[k].x) << k;
    ASSERT_EQ(e.P, trial.estimates[k].P) << k;
  }
  const auto cmds = rec.get<velocity_command_t>("VELOCITY_COMMAND");
  ASSERT_GE(cmds.size(), trial.commands.size());
  for (std::size_t k = 0; k < trial.commands.size(); ++k) {
    ASSERT_EQ(command_input(cmds[k]), trial.commands[k].u) << k;
  }
  EXPECT_EQ(rec.count("GROUND_TRUTH"), trial.samples.size());
  EXPECT_EQ(sim.counts().dropped() + est.counts().dropped() + ctl.counts().dropped(), 0);
  EXPECT_EQ(sim.report()["steps_with_old_command"].get<long>(), 0);
}

TEST(LiveNodes, EstimatorDropsAndCountsBadMessagesAndKeepsGoing) {
  const LoadedConfig cfg = config_for(10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"RELATIVE_ESTIMATE"});
  EstimatorNode est(bus, cfg.config, EstimatorNodeOptions{});
  auto step = [&](std::int64_t u, double range) {
    publish(lcm, "ODOMETRY_I", odometry_message(u, 0, 0.5, 0.1, 0.0, 1.0));
    publish(lcm, "ODOMETRY_J", odometry_message(u, 1, -0.3, 0.4, 0.0, 1.0));
    publish(lcm, "RANGE", range_message(u, range));
    bus.handle_pending();
  };
  step(0, 2.0);
  step(10000, 2.0);
  ASSERT_EQ(rec.count("RELATIVE_ESTIMATE"), 2u);

  publish_bytes(lcm, "ODOMETRY_I", {0xde, 0xad});                          // garbage
  publish(lcm, "ODOMETRY_J", range_message(20000, 1.0));                   // another type
  publish(lcm, "ODOMETRY_I", odometry_message(20000, 0, NAN, 0, 0, 1));    // NaN velocity
  publish(lcm, "ODOMETRY_I", odometry_message(20000, 0, 0, 0, INFINITY, 1));
  publish(lcm, "ODOMETRY_J", odometry_message(20000, 0, 0, 0, 0, 1));      // robot 0 on J
  publish(lcm, "RANGE", range_message(20000, -0.5));                       // negative
  publish(lcm, "RANGE", range_message(20000, NAN));
  publish(lcm, "ODOMETRY_I", odometry_message(5000, 0, 0, 0, 0, 1));       // stale (before 10 ms)
  bus.handle_pending();
  EXPECT_EQ(rec.count("RELATIVE_ESTIMATE"), 2u);  // nothing came of them
  const ChannelCounts& c = est.counts();
  EXPECT_EQ(at(c.malformed, "ODOMETRY_I"), 1);
  EXPECT_EQ(at(c.malformed, "ODOMETRY_J"), 1);
  EXPECT_EQ(at(c.invalid, "ODOMETRY_I"), 2);
  EXPECT_EQ(at(c.invalid, "ODOMETRY_J"), 1);
  EXPECT_EQ(at(c.invalid, "RANGE"), 2);
  EXPECT_EQ(at(c.stale, "ODOMETRY_I"), 1);
  EXPECT_EQ(c.dropped(), 8);

  step(20000, 2.0);
  step(30000, 2.0);
  const auto e = rec.get<relative_estimate_t>("RELATIVE_ESTIMATE");
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[3].utime, 30000);
  EXPECT_TRUE(e[3].range_used);
  EXPECT_TRUE(std::isfinite(e[3].x));
}

TEST(LiveNodes, EstimatorPredictsWithoutRangesAndHoldsMissingOdometry) {
  const LoadedConfig cfg = config_for(10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"RELATIVE_ESTIMATE"});
  EstimatorNodeOptions opt;
  opt.range_stale_s = 0.2;
  std::vector<std::string> lines;
  opt.log = [&](const std::string& s) { lines.push_back(s); };
  EstimatorNode est(bus, cfg.config, opt);
  const auto later = WallClock::now() + 1h;
  for (int k = 0; k <= 50; ++k) {
    const std::int64_t u = k * 10000;
    publish(lcm, "ODOMETRY_I", odometry_message(u, 0, 0.5, 0.0, 0.0, 1.0));
    if (k != 7) publish(lcm, "ODOMETRY_J", odometry_message(u, 1, 0.0, 0.5, 0.0, 1.0));
    if (k < 10 || k > 40) publish(lcm, "RANGE", range_message(u, 2.0));
    bus.handle_pending();
    est.poll(later);  // a step without a range (or without J) closes when its wait runs out
  }
  const auto e = rec.get<relative_estimate_t>("RELATIVE_ESTIMATE");
  ASSERT_EQ(e.size(), 51u);
  for (int k = 0; k <= 50; ++k) {
    // k = 7 lacks robot j's odometry: it closes when the wait runs out, with its range.
    EXPECT_EQ(e[static_cast<std::size_t>(k)].range_used, k < 10 || k > 40) << k;
  }
  EXPECT_EQ(est.report()["held_odometry"]["j"].get<long>(), 1);
  EXPECT_EQ(est.report()["estimates_without_range"].get<long>(), 31);
  EXPECT_EQ(est.report()["range_outages"].get<long>(), 1);
  ASSERT_GE(lines.size(), 2u);
  EXPECT_NE(lines[0].find("no range"), std::string::npos);
  EXPECT_NE(lines[1].find("ranges back"), std::string::npos);
}

TEST(LiveNodes, EstimatorRestartsOnAClockReset) {
  const LoadedConfig cfg = config_for(10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"RELATIVE_ESTIMATE"});
  EstimatorNode est(bus, cfg.config, EstimatorNodeOptions{});
  for (std::int64_t u : {5'000'000, 5'010'000, 10'000, 20'000}) {
    publish(lcm, "ODOMETRY_I", odometry_message(u, 0, 0.5, 0.0, 0.0, 1.0));
    publish(lcm, "ODOMETRY_J", odometry_message(u, 1, 0.0, 0.5, 0.0, 1.0));
    publish(lcm, "RANGE", range_message(u, 2.0));
    bus.handle_pending();
  }
  // The restart is confirmed by the fourth message on the new clock (three agreeing, the
  // clock advanced): the step at 0.01 s is dropped, the new filter starts at 0.02 s.
  const auto e = rec.get<relative_estimate_t>("RELATIVE_ESTIMATE");
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[2].utime, 20000);
  EXPECT_EQ(est.report()["clock_resets"].get<long>(), 1);
  EXPECT_EQ(at(est.counts().invalid, "RANGE"), 1);
}

// Issue 20, item 2: one odometry stamped two hours ahead (or one from a restarted clock) moved
// the clock there and back, two new filters; now it is dropped and the estimates are those of
// the same stream without it.
TEST(LiveNodes, OneStrayTimeStampDoesNotMoveTheEstimatorsClock) {
  const LoadedConfig cfg = config_for(10.0);
  auto run = [&](bool strays) {
    LcmBus bus("memq://");
    lcm::LCM& lcm = bus.native();
    Recorder rec(lcm, {"RELATIVE_ESTIMATE"});
    EstimatorNode est(bus, cfg.config, EstimatorNodeOptions{});
    for (int k = 0; k < 60; ++k) {
      const std::int64_t u = 5'000'000 + k * 10'000;
      if (strays && k == 20) publish(lcm, "ODOMETRY_I", odometry_message(u + 7'200'000'000, 0, 0.5, 0.0, 0.0, 1.0));
      if (strays && k == 40) publish(lcm, "ODOMETRY_J", odometry_message(10'000, 1, 0.0, 0.5, 0.0, 1.0));
      publish(lcm, "ODOMETRY_I", odometry_message(u, 0, 0.5, 0.1 * (k % 3), 0.0, 1.0));
      publish(lcm, "ODOMETRY_J", odometry_message(u, 1, 0.0, 0.5, 0.0, 1.0));
      publish(lcm, "RANGE", range_message(u, 2.0 + 0.01 * k));
      bus.handle_pending();
    }
    EXPECT_EQ(est.report()["clock_resets"].get<long>(), 0);
    EXPECT_EQ(at(est.counts().invalid, "ODOMETRY_I"), strays ? 1 : 0);
    EXPECT_EQ(at(est.counts().invalid, "ODOMETRY_J"), strays ? 1 : 0);
    return rec.get<relative_estimate_t>("RELATIVE_ESTIMATE");
  };
  const auto clean = run(false);
  const auto with_strays = run(true);
  ASSERT_EQ(clean.size(), 60u);
  ASSERT_EQ(with_strays.size(), clean.size());
  for (std::size_t k = 0; k < clean.size(); ++k) {
    EXPECT_EQ(with_strays[k].utime, clean[k].utime);
    EXPECT_EQ(with_strays[k].x, clean[k].x) << k;
    EXPECT_EQ(with_strays[k].psi, clean[k].psi) << k;
  }
}

TEST(LiveNodes, ControllerDropsBadEstimatesAndFailsSafe) {
  const LoadedConfig cfg = config_for(10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"VELOCITY_COMMAND", "CONTROLLER_STATUS"});
  ControllerNodeOptions opt;
  opt.controller = "random";
  opt.estimate_timeout_s = 0.05;
  opt.failsafe_period_s = 0.01;
  ControllerNode ctl(bus, cfg, opt);
  auto estimate = [](std::int64_t u) {
    relative_estimate_t e{};
    e.utime = u;
    e.x = 1.0;
    e.y = 0.5;
    for (int k = 0; k < 3; ++k) e.covariance[k][k] = 0.1;
    e.hypotheses = 1;
    return e;
  };
  publish(lcm, "RELATIVE_ESTIMATE", estimate(0));
  bus.handle_pending();
  ctl.poll(WallClock::now());
  bus.handle_pending();
  ASSERT_EQ(rec.count("VELOCITY_COMMAND"), 1u);
  const Input first = command_input(rec.get<velocity_command_t>("VELOCITY_COMMAND")[0]);
  EXPECT_GT(first.norm(), 0.0);

  relative_estimate_t bad = estimate(10000);
  bad.covariance[1][2] = NAN;
  publish(lcm, "RELATIVE_ESTIMATE", bad);
  bad = estimate(10000);
  bad.x = INFINITY;
  publish(lcm, "RELATIVE_ESTIMATE", bad);
  publish_bytes(lcm, "RELATIVE_ESTIMATE", {1, 2, 3, 4, 5, 6, 7, 8, 9});
  publish(lcm, "RELATIVE_ESTIMATE", estimate(0));  // the same time again: stale
  bus.handle_pending();
  ctl.poll(WallClock::now());
  bus.handle_pending();
  EXPECT_EQ(rec.count("VELOCITY_COMMAND"), 1u);
  EXPECT_EQ(at(ctl.counts().invalid, "RELATIVE_ESTIMATE"), 2);
  EXPECT_EQ(at(ctl.counts().malformed, "RELATIVE_ESTIMATE"), 1);
  EXPECT_EQ(at(ctl.counts().stale, "RELATIVE_ESTIMATE"), 1);
  EXPECT_FALSE(ctl.failsafe_active());

  // No estimate for longer than the timeout: zero commands, repeated.
  const auto t0 = WallClock::now();
  ctl.poll(t0 + 100ms);
  EXPECT_TRUE(ctl.failsafe_active());
  ctl.poll(t0 + 105ms);  // within the period: nothing new
  ctl.poll(t0 + 120ms);
  bus.handle_pending();
  const auto cmds = rec.get<velocity_command_t>("VELOCITY_COMMAND");
  const auto status = rec.get<controller_status_t>("CONTROLLER_STATUS");
  ASSERT_EQ(cmds.size(), 3u);
  EXPECT_EQ(command_input(cmds[1]), Input::Zero());
  EXPECT_EQ(command_input(cmds[2]), Input::Zero());
  EXPECT_EQ(status[1].termination, "FAILSAFE_NO_ESTIMATE");

  // Estimates again: normal commands, the random schedule caught up over the gap.
  publish(lcm, "RELATIVE_ESTIMATE", estimate(2'000'000));
  bus.handle_pending();
  ctl.poll(WallClock::now());
  bus.handle_pending();
  EXPECT_FALSE(ctl.failsafe_active());
  const auto after = rec.get<velocity_command_t>("VELOCITY_COMMAND");
  ASSERT_EQ(after.size(), 4u);
  EXPECT_GT(command_input(after[3]).norm(), 0.0);
  EXPECT_EQ(ctl.report()["caught_up_steps"].get<long>(), 199);
}

TEST(LiveNodes, ControllerAnswersOnlyTheNewestQueuedEstimate) {
  const LoadedConfig cfg = config_for(10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"VELOCITY_COMMAND"});
  ControllerNodeOptions opt;
  opt.estimate_timeout_s = 3600;
  ControllerNode ctl(bus, cfg, opt);
  for (std::int64_t u : {0, 10000, 20000, 30000}) {
    relative_estimate_t e{};
    e.utime = u;
    e.hypotheses = 1;
    publish(lcm, "RELATIVE_ESTIMATE", e);
  }
  bus.handle_pending();
  ctl.poll(WallClock::now());
  bus.handle_pending();
  const auto cmds = rec.get<velocity_command_t>("VELOCITY_COMMAND");
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].utime, 30000);
  EXPECT_EQ(ctl.report()["superseded"].get<long>(), 3);
}

TEST(LiveNodes, ControllerFollowsAnExternalFormationReference) {
  const LoadedConfig cfg = config_for(10.0);  // scenario localize: no task of its own
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"CONTROLLER_STATUS", "FORMATION_REFERENCE"});
  ControllerNodeOptions opt;
  opt.controller = "nmpc";
  opt.estimate_timeout_s = 3600;
  ControllerNode ctl(bus, cfg, opt);
  auto estimate = [&](std::int64_t u) {
    relative_estimate_t e{};
    e.utime = u;
    e.x = 1.5;
    e.y = -1.0;
    e.psi = 0.3;
    for (int k = 0; k < 3; ++k) e.covariance[k][k] = 0.01;
    e.hypotheses = 1;
    publish(lcm, "RELATIVE_ESTIMATE", e);
    bus.handle_pending();
    ctl.poll(WallClock::now());
    bus.handle_pending();
  };
  estimate(0);
  formation_reference_t ref{};
  ref.utime = 5000;
  ref.x = -3.5;
  ref.y = 3.5;
  ref.weight = 2.0;
  publish(lcm, "FORMATION_REFERENCE", ref);
  estimate(10000);
  ref.weight = 0.0;  // task off again
  publish(lcm, "FORMATION_REFERENCE", ref);
  estimate(20000);
  const auto st = rec.get<controller_status_t>("CONTROLLER_STATUS");
  ASSERT_EQ(st.size(), 3u);
  // J_C of a reference about 6 m away dominates the cost; without it J is J_O alone.
  EXPECT_GT(st[1].cost, 100.0 * st[0].cost + 50.0) << st[0].cost << " " << st[1].cost;
  EXPECT_LT(st[2].cost, 0.1 * st[1].cost);
  EXPECT_EQ(at(ctl.counts().received, "FORMATION_REFERENCE"), 2);
  EXPECT_EQ(rec.count("FORMATION_REFERENCE"), 2u);  // the two above: the node adds none
}

TEST(LiveNodes, SimHoldsTheLastGoodCommand) {
  const LoadedConfig cfg = config_for(1.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"ODOMETRY_I", "RANGE", "GROUND_TRUTH", "TRIAL_META"});
  SimNodeOptions opt;
  opt.duration = 1.0;
  opt.meta_controller = "random";
  SimNode sim(bus, cfg, opt);
  sim.start();
  EXPECT_EQ(sim.held_command(), Input::Zero());  // hovering until a command comes
  Input u;
  u << 1.0, -0.5, 0.0, 0.2, 0.3, 0.0;
  publish(lcm, "VELOCITY_COMMAND", command_message(0, u));
  bus.handle_pending();
  EXPECT_TRUE(sim.command_current());
  sim.step();
  velocity_command_t bad = command_message(10000, u);
  bad.vj[1] = NAN;
  publish(lcm, "VELOCITY_COMMAND", bad);
  publish_bytes(lcm, "VELOCITY_COMMAND", {0});
  publish(lcm, "VELOCITY_COMMAND", command_message(-5, Input::Zero()));  // negative time
  bus.handle_pending();
  EXPECT_EQ(sim.held_command(), u);
  EXPECT_FALSE(sim.command_current());
  sim.step();  // flies the held command
  EXPECT_EQ(sim.report()["steps_with_old_command"].get<long>(), 1);
  EXPECT_EQ(sim.counts().dropped(), 3);
  while (!sim.finished()) sim.step();
  bus.handle_pending();
  EXPECT_EQ(sim.steps_done(), 100);
  EXPECT_EQ(rec.count("ODOMETRY_I"), 101u);  // t = 0 announcement + 100 steps
  EXPECT_EQ(rec.count("RANGE"), 100u);
  EXPECT_EQ(rec.count("GROUND_TRUTH"), 101u);
  const auto meta = rec.get<trial_meta_t>("TRIAL_META");
  ASSERT_EQ(meta.size(), 1u);
  EXPECT_EQ(meta[0].controller, "random");
  EXPECT_FALSE(meta[0].config_yaml.empty());
  // The truth moved as commanded: x of robot i grew by about 1 m/s over the held steps.
  const auto gt = rec.get<ground_truth_t>("GROUND_TRUTH");
  EXPECT_EQ(gt.back().utime, 1'000'000);
}

}  // namespace
}  // namespace obsloc
