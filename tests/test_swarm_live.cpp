// The swarm's live nodes on an in-process memq:// bus: in lockstep they reproduce the
// in-process swarm trial (random baseline and swarm NMPC) estimate for estimate and command for
// command; bad and missing input is dropped, counted or held as documented; the failsafe
// commands every robot to zero.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "lcm_messages.hpp"
#include "obsloc/app/swarm_controller_runner.hpp"
#include "obsloc/app/swarm_live_nodes.hpp"
#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/control/swarm_random_controller.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/event_log.hpp"
#include "obsloc/io/swarm_flight_log.hpp"

namespace obsloc {
namespace {

using namespace std::chrono_literals;

LoadedConfig swarm_config(int robots, const std::string& pairs, const std::string& estimator,
                          double duration, int range_period_steps = 1, const std::string& more = "") {
  return load_config_text("trial:\n  duration: " + std::to_string(duration) + "\nsim:\n  robots: " +
                              std::to_string(robots) + "\n  range_pairs: " + pairs +
                              "\n  range_period_steps: " + std::to_string(range_period_steps) +
                              "\nestimator:\n  swarm: " + estimator + "\n" + more,
                          "test");
}

// Every message of the given channels, raw, in arrival order.
class Recorder {
 public:
  Recorder(lcm::LCM& lcm, const std::vector<std::string>& channels) {
    // The plain-function API, as the bus uses (GCC's -fsanitize=vptr and LCM's member handlers).
    const auto on = [](const lcm::ReceiveBuffer* rbuf, const std::string& channel, Recorder* self) {
      const auto* p = static_cast<const std::uint8_t*>(rbuf->data);
      self->raw_[channel].emplace_back(p, p + rbuf->data_size);
    };
    for (const auto& c : channels) lcm.subscribeFunction(c, +on, this)->setQueueCapacity(100000);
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

 private:
  std::map<std::string, std::vector<std::vector<std::uint8_t>>> raw_;
};

template <class Record>
void send(lcm::LCM& lcm, const std::string& channel, const Record& r) {
  const auto m = to_message(r);
  ASSERT_EQ(lcm.publish(channel, &m), 0);
}

void send_bytes(lcm::LCM& lcm, const std::string& channel, std::vector<std::uint8_t> b) {
  ASSERT_EQ(lcm.publish(channel, b.data(), static_cast<unsigned>(b.size())), 0);
}

long at(const std::map<std::string, long>& m, const std::string& k) {
  const auto it = m.find(k);
  return it == m.end() ? 0 : it->second;
}

// The SWARM_ESTIMATE, SWARM_COMMAND and CONTROLLER_STATUS records of a swarm trial's log, in order.
struct TrialLog {
  std::vector<SwarmEstimateRecord> estimates;
  std::vector<SwarmCommandRecord> commands;
  std::vector<StatusRecord> statuses;
  long truths = 0;
};
TrialLog read_trial_log(const std::string& path) {
  TrialLog out;
  EventLogReader reader(path);
  EventLogEvent ev;
  while (reader.next(ev)) {
    if (ev.channel == channel::kSwarmEstimate) {
      swarm_estimate_t m;
      EXPECT_TRUE(decode_message(ev.data.data(), ev.data.size(), m));
      out.estimates.push_back(to_record(m));
    } else if (ev.channel == channel::kSwarmCommand) {
      swarm_command_t m;
      EXPECT_TRUE(decode_message(ev.data.data(), ev.data.size(), m));
      out.commands.push_back(to_record(m));
    } else if (ev.channel == channel::kControllerStatus) {
      controller_status_t m;
      EXPECT_TRUE(decode_message(ev.data.data(), ev.data.size(), m));
      out.statuses.push_back(to_record(m));
    } else if (ev.channel == channel::kSwarmGroundTruth) {
      ++out.truths;
    }
  }
  return out;
}

void expect_same_estimate(const SwarmEstimateRecord& a, const SwarmEstimateRecord& b, std::size_t k) {
  ASSERT_EQ(a.utime, b.utime) << k;
  ASSERT_EQ(a.estimator, b.estimator) << k;
  ASSERT_EQ(a.followers.size(), b.followers.size()) << k;
  for (std::size_t f = 0; f < a.followers.size(); ++f) {
    ASSERT_EQ(a.followers[f].robot, b.followers[f].robot) << k;
    ASSERT_EQ(a.followers[f].x, b.followers[f].x) << "estimate " << k << ", follower " << f + 1;
    ASSERT_EQ(a.followers[f].P, b.followers[f].P) << "estimate " << k << ", follower " << f + 1;
    ASSERT_EQ(a.followers[f].hypotheses, b.followers[f].hypotheses) << k;
    ASSERT_EQ(a.followers[f].joined, b.followers[f].joined) << k;
  }
}

// The same solver report but for its wall-clock solve time.
void expect_same_status(const StatusRecord& a, const StatusRecord& b, std::size_t k) {
  ASSERT_EQ(a.utime, b.utime) << k;
  ASSERT_EQ(a.controller, b.controller) << k;
  const ControllerStatus& x = a.status;
  const ControllerStatus& y = b.status;
  ASSERT_EQ(x.iterations, y.iterations) << k;
  ASSERT_EQ(x.cost, y.cost) << k;
  ASSERT_EQ(x.cost_observability, y.cost_observability) << k;
  ASSERT_EQ(x.f_O, y.f_O) << k;
  ASSERT_EQ(x.termination, y.termination) << k;
  ASSERT_EQ(x.fallback, y.fallback) << k;
  ASSERT_EQ(x.solver_failures, y.solver_failures) << k;
  ASSERT_EQ(x.max_violation_dynamics, y.max_violation_dynamics) << k;
  ASSERT_EQ(x.max_violation_d_safe, y.max_violation_d_safe) << k;
  ASSERT_EQ(x.max_violation_position, y.max_violation_position) << k;
}

// Sim, estimator and controller on one memq bus, stepped by hand in lockstep: every SWARM_ESTIMATE,
// SWARM_COMMAND and CONTROLLER_STATUS (the NMPC's) equals the in-process trial's, bit for bit
// (but the solve time). With range_period_steps 2 half the steps have no range and close by their
// wait (polled as if it had run out).
void expect_lockstep_reproduces_trial(const LoadedConfig& cfg, std::uint64_t seed,
                                      const std::string& controller = "random") {
  const double duration = cfg.config.trial.duration;
  TrialSpec spec;
  spec.controller = controller;
  spec.seed = seed;
  // Two tests call this; ctest -j runs them side by side: each its own file.
  spec.log_path = testing::TempDir() + "obsloc_swarm_live_" +
                  testing::UnitTest::GetInstance()->current_test_info()->name() + ".lcmlog";
  run_swarm_trial(cfg, spec);
  const TrialLog trial = read_trial_log(spec.log_path);
  ASSERT_EQ(trial.estimates.size(), static_cast<std::size_t>(cfg.config.trial.steps()) + 1);

  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"SWARM_ESTIMATE", "SWARM_COMMAND", "CONTROLLER_STATUS", "SWARM_GROUND_TRUTH",
                     "RANGE", "TRIAL_META"});
  SimNodeOptions so;
  so.seed = seed;
  so.duration = duration;
  so.lockstep = true;
  so.meta_controller = controller;
  SwarmSimNode sim(bus, cfg, so);
  EstimatorNodeOptions eo;
  eo.duration = duration;
  SwarmEstimatorNode est(bus, cfg.config, eo);
  ControllerNodeOptions co;
  co.controller = controller;
  co.seed = seed;
  co.estimate_timeout_s = 3600.0;
  co.duration = duration;
  SwarmControllerNode ctl(bus, cfg, co);

  const auto later = WallClock::now() + 1h;  // a step without a range closes by its wait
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
  est.poll(later);  // the last step (its range may not come)
  bus.handle_pending();
  ctl.poll(WallClock::now());
  EXPECT_TRUE(est.finished());
  EXPECT_TRUE(ctl.finished());

  std::vector<SwarmEstimateRecord> live;
  for (const auto& m : rec.get<swarm_estimate_t>("SWARM_ESTIMATE")) live.push_back(to_record(m));
  ASSERT_EQ(live.size(), trial.estimates.size());
  for (std::size_t k = 0; k < live.size(); ++k) expect_same_estimate(live[k], trial.estimates[k], k);
  const auto cmds = rec.get<swarm_command_t>("SWARM_COMMAND");
  ASSERT_EQ(cmds.size(), trial.commands.size());
  for (std::size_t k = 0; k < cmds.size(); ++k) {
    const SwarmCommandRecord c = to_record(cmds[k]);
    ASSERT_EQ(c.utime, trial.commands[k].utime) << k;
    ASSERT_EQ(c.velocity, trial.commands[k].velocity) << k;
    ASSERT_EQ(c.controller, controller) << k;
  }
  const auto statuses = rec.get<controller_status_t>("CONTROLLER_STATUS");
  ASSERT_EQ(statuses.size(), trial.statuses.size());
  for (std::size_t k = 0; k < statuses.size(); ++k) expect_same_status(to_record(statuses[k]), trial.statuses[k], k);
  if (controller == "nmpc") {
    ASSERT_EQ(statuses.size(), cmds.size());  // one report per command
    EXPECT_GT(trial.statuses.back().status.iterations, 0);
    EXPECT_EQ(ctl.report()["solver_failures"].get<int>(), trial.statuses.back().status.solver_failures);
  } else {
    EXPECT_TRUE(statuses.empty());
  }
  EXPECT_EQ(static_cast<long>(rec.count("SWARM_GROUND_TRUTH")), trial.truths);
  EXPECT_EQ(rec.count("TRIAL_META"), 1u);
  EXPECT_EQ(sim.counts().dropped() + est.counts().dropped() + ctl.counts().dropped(), 0);
  EXPECT_EQ(sim.report()["steps_with_old_command"].get<long>(), 0);
  EXPECT_EQ(est.report()["estimates"].get<long>(), static_cast<long>(trial.estimates.size()));
  EXPECT_EQ(est.report()["ranges_used"].get<long>(), static_cast<long>(rec.count("RANGE")));
}

TEST(SwarmLive, LockstepOnMemqReproducesTheInProcessJointTrial) {
  expect_lockstep_reproduces_trial(swarm_config(4, "all", "joint", 4.0), 21);
}

TEST(SwarmLive, LockstepOnMemqReproducesTheInProcessStarTrialWithStepsWithoutRanges) {
  expect_lockstep_reproduces_trial(swarm_config(5, "star", "star", 3.0, 2), 8);
}

// The swarm NMPC over LCM plans what it plans in process: the same commands and solver reports.
TEST(SwarmLive, LockstepOnMemqReproducesTheInProcessNmpcTrial) {
  expect_lockstep_reproduces_trial(swarm_config(3, "all", "joint", 3.0), 2, "nmpc");
}

// ... also with the formation task (J_C's reference moves with the step's time) and steps
// without a range.
TEST(SwarmLive, LockstepOnMemqReproducesTheInProcessNmpcFormationOfFourWithStepsWithoutRanges) {
  // The circle, whose reference depends on t, from 1 s.
  const LoadedConfig cfg =
      swarm_config(4, "star", "star", 2.0, 2, "task:\n  scenario: formation\n  circle_start: 1.0\n");
  ASSERT_TRUE(cfg.config.task.circle_start == 1.0 && cfg.config.task.scenario == "formation");
  expect_lockstep_reproduces_trial(cfg, 5, "nmpc");
}

// `obsloc live --robots M` evaluates its recording from the recorded SWARM_ESTIMATE messages:
// over a trial's log that gives the trial's own metrics (the log does not record reseeds).
TEST(SwarmLive, EvaluationOfARecordingsEstimatesGivesTheTrialsMetrics) {
  const LoadedConfig cfg = swarm_config(4, "all", "joint", 12.0);
  TrialSpec spec;
  spec.seed = 3;
  spec.log_path = testing::TempDir() + "obsloc_swarm_live_evaluate.lcmlog";
  const SwarmTrialResult trial = run_swarm_trial(cfg, spec);
  const SwarmFlightLog log = read_swarm_lcm_log(spec.log_path);
  ASSERT_EQ(log.estimates.size(), 1201u);
  const auto r = evaluate_swarm_estimates(log, cfg.config);
  ASSERT_TRUE(r);
  auto strip = [](nlohmann::ordered_json j) {
    j.erase("wall_s");
    j.erase("reseeds");
    return j;
  };
  EXPECT_EQ(strip(to_json(*r)), strip(to_json(trial)));
  EXPECT_TRUE(to_json(trial)["followers"]["3"]["t_conv"].is_number());  // something to compare
  EXPECT_THROW(evaluate_swarm_estimates(log, swarm_config(5, "all", "joint", 12.0).config), std::invalid_argument);
}

TEST(SwarmLive, SimPublishesEveryRobotAndHoldsTheLastGoodCommand) {
  const LoadedConfig cfg = swarm_config(4, "all", "joint", 1.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"ODOMETRY_I", "ODOMETRY_J", "ODOMETRY_J2", "ODOMETRY_J3", "RANGE",
                     "SWARM_GROUND_TRUTH", "TRIAL_META"});
  SimNodeOptions opt;
  opt.duration = 1.0;
  opt.meta_controller = "random";
  SwarmSimNode sim(bus, cfg, opt);
  sim.start();
  const std::vector<BodyVelocity> hover(4, BodyVelocity::Zero());
  EXPECT_EQ(sim.held_command(), hover);
  const std::vector<BodyVelocity> u = {BodyVelocity(1.0, 0.0, 0.0), BodyVelocity(0.0, 0.5, 0.0),
                                       BodyVelocity(-0.5, 0.0, 0.1), BodyVelocity(0.2, 0.2, 0.0)};
  send(lcm, "SWARM_COMMAND", SwarmCommandRecord{0, "random", u});
  bus.handle_pending();
  EXPECT_TRUE(sim.command_current());
  sim.step();
  SwarmCommandRecord bad{10000, "random", u};
  bad.velocity[2][1] = NAN;
  send(lcm, "SWARM_COMMAND", bad);                                                  // non-finite
  send(lcm, "SWARM_COMMAND", SwarmCommandRecord{10000, "random", {u[0], u[1], u[2]}});  // 3 robots
  send_bytes(lcm, "SWARM_COMMAND", {0, 1});                                         // garbage
  send(lcm, "SWARM_COMMAND", SwarmCommandRecord{-5, "random", hover});               // negative time
  bus.handle_pending();
  EXPECT_EQ(sim.held_command(), u);
  EXPECT_FALSE(sim.command_current());
  sim.step();  // flies the held command
  EXPECT_EQ(sim.report()["steps_with_old_command"].get<long>(), 1);
  EXPECT_EQ(at(sim.counts().invalid, "SWARM_COMMAND"), 3);
  EXPECT_EQ(at(sim.counts().malformed, "SWARM_COMMAND"), 1);
  EXPECT_EQ(sim.counts().dropped(), 4);
  while (!sim.finished()) sim.step();
  bus.handle_pending();
  EXPECT_EQ(sim.steps_done(), 100);
  for (const char* ch : {"ODOMETRY_I", "ODOMETRY_J", "ODOMETRY_J2", "ODOMETRY_J3"}) {
    EXPECT_EQ(rec.count(ch), 101u) << ch;  // t = 0 announcement + 100 steps
  }
  EXPECT_EQ(rec.count("SWARM_GROUND_TRUTH"), 101u);
  EXPECT_EQ(rec.count("TRIAL_META"), 1u);
  // One range per step, cycling through the six pairs of four robots in schedule order.
  const auto ranges = rec.get<range_t>("RANGE");
  ASSERT_EQ(ranges.size(), 100u);
  const std::vector<RobotPair> pairs = ranging_pairs(4, "all");
  for (std::size_t k = 0; k < ranges.size(); ++k) {
    EXPECT_EQ((RobotPair{ranges[k].from_robot, ranges[k].to_robot}), pairs[k % pairs.size()]) << k;
    EXPECT_EQ(ranges[k].utime, static_cast<std::int64_t>(k + 1) * 10000);
  }
  // Robot 0 flew about 1 m/s along its x for the two commanded steps and the 98 held ones.
  const auto truth = rec.get<swarm_truth_t>("SWARM_GROUND_TRUTH");
  const SwarmTruthRecord first = to_record(truth.front()), last = to_record(truth.back());
  EXPECT_NEAR(std::hypot(last.poses[0].x - first.poses[0].x, last.poses[0].y - first.poses[0].y), 1.0, 1e-9);
}

// Issue 20, item 2, for the swarm's estimator: one odometry two hours ahead does not move
// the clock; a clock that the following messages confirm does.
TEST(SwarmLive, OneStrayTimeStampDoesNotMoveTheEstimatorsClock) {
  const LoadedConfig cfg = swarm_config(3, "all", "joint", 10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"SWARM_ESTIMATE"});
  SwarmEstimatorNode est(bus, cfg.config, EstimatorNodeOptions{});
  auto step = [&](std::int64_t u) {
    for (int r = 0; r < 3; ++r) send(lcm, channel::odometry(r), OdometryRecord{u, r, 0.1 * r, 0.2, 0.0, 1.0});
    send(lcm, "RANGE", RangeRecord{u, 0, 2, 2.0});
    bus.handle_pending();
  };
  for (int k = 0; k < 10; ++k) step(k * 10000);
  send(lcm, "ODOMETRY_J2", OdometryRecord{7'200'000'000, 2, 0.0, 0.0, 0.0, 1.0});
  for (int k = 10; k < 20; ++k) step(k * 10000);
  EXPECT_EQ(est.report()["clock_resets"].get<long>(), 0);
  EXPECT_EQ(at(est.counts().invalid, "ODOMETRY_J2"), 1);
  auto e = rec.get<swarm_estimate_t>("SWARM_ESTIMATE");
  ASSERT_EQ(e.size(), 20u);
  EXPECT_EQ(e.back().utime, 190000);
  // A jump the next steps confirm: a new filter there, from the first message of the second
  // step on the new clock (the first step's four messages agree but do not advance).
  for (int k = 0; k < 3; ++k) step(7'200'000'000 + k * 10000);
  EXPECT_EQ(est.report()["clock_resets"].get<long>(), 1);
  e = rec.get<swarm_estimate_t>("SWARM_ESTIMATE");
  ASSERT_EQ(e.size(), 22u);
  EXPECT_EQ(e[20].utime, 7'200'010'000);
}

TEST(SwarmLive, EstimatorDropsAndCountsBadMessagesAndKeepsGoing) {
  const LoadedConfig cfg = swarm_config(4, "all", "joint", 10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"SWARM_ESTIMATE"});
  SwarmEstimatorNode est(bus, cfg.config, EstimatorNodeOptions{});
  auto step = [&](std::int64_t u) {
    for (int r = 0; r < 4; ++r) send(lcm, channel::odometry(r), OdometryRecord{u, r, 0.1 * r, 0.2, 0.0, 1.0});
    send(lcm, "RANGE", RangeRecord{u, 0, 2, 2.0});
    bus.handle_pending();
  };
  step(0);
  step(10000);
  ASSERT_EQ(rec.count("SWARM_ESTIMATE"), 2u);

  send_bytes(lcm, "ODOMETRY_J2", {0xde, 0xad});                                    // garbage
  send(lcm, "ODOMETRY_J3", RangeRecord{20000, 0, 1, 1.0});                           // another type
  send(lcm, "ODOMETRY_J2", OdometryRecord{20000, 2, NAN, 0.0, 0.0, 1.0});            // NaN velocity
  send(lcm, "ODOMETRY_J3", OdometryRecord{20000, 2, 0.0, 0.0, 0.0, 1.0});            // robot 2 on J3
  send(lcm, "RANGE", RangeRecord{20000, 1, 5, 2.0});                                 // robot 5 of 4
  send(lcm, "RANGE", RangeRecord{20000, 2, 2, 2.0});                                 // a robot to itself
  send(lcm, "RANGE", RangeRecord{20000, 1, 3, INFINITY});
  send(lcm, "ODOMETRY_J2", OdometryRecord{5000, 2, 0.0, 0.0, 0.0, 1.0});             // stale
  bus.handle_pending();
  EXPECT_EQ(rec.count("SWARM_ESTIMATE"), 2u);  // nothing came of them
  const ChannelCounts& c = est.counts();
  EXPECT_EQ(at(c.malformed, "ODOMETRY_J2"), 1);
  EXPECT_EQ(at(c.malformed, "ODOMETRY_J3"), 1);
  EXPECT_EQ(at(c.invalid, "ODOMETRY_J2"), 1);
  EXPECT_EQ(at(c.invalid, "ODOMETRY_J3"), 1);
  EXPECT_EQ(at(c.invalid, "RANGE"), 3);
  EXPECT_EQ(at(c.stale, "ODOMETRY_J2"), 1);
  EXPECT_EQ(c.dropped(), 8);

  step(20000);
  step(30000);
  const auto e = rec.get<swarm_estimate_t>("SWARM_ESTIMATE");
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[3].utime, 30000);
  EXPECT_EQ(e[3].followers, 3);
  EXPECT_TRUE(std::isfinite(e[3].x[1]));
  EXPECT_EQ(est.report()["ranges_used"].get<long>(), 4);
}

// Robot 2's odometry does not come for one step: the step closes on its wait with robot 2's
// last odometry held, counted, and the estimate is what the estimator gives with that held
// velocity. Steps without ranges only predict, and a long silence is an outage.
TEST(SwarmLive, EstimatorHoldsAMissingRobotsOdometryAndPredictsWithoutRanges) {
  const LoadedConfig cfg = swarm_config(3, "all", "joint", 10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"SWARM_ESTIMATE"});
  EstimatorNodeOptions opt;
  opt.range_stale_s = 0.2;
  std::vector<std::string> lines;
  opt.log = [&](const std::string& s) { lines.push_back(s); };
  SwarmEstimatorNode est(bus, cfg.config, opt);
  const auto reference = make_swarm_estimator("joint", 3, cfg.config.estimator, cfg.config.ekf);
  std::vector<BodyVelocity> v(3, BodyVelocity::Zero());
  const std::vector<double> h = {1.0, 1.2, 1.4};
  const std::vector<RobotPair> pairs = ranging_pairs(3, "all");
  const auto later = WallClock::now() + 1h;
  for (int k = 0; k <= 50; ++k) {
    const std::int64_t u = k * 10000;
    const std::vector<BodyVelocity> now = {BodyVelocity(0.5, 0.0, 0.0), BodyVelocity(0.0, 0.4 + 0.01 * k, 0.0),
                                           BodyVelocity(-0.3, 0.1 * std::sin(k), 0.05)};
    for (int r = 0; r < 3; ++r) {
      if (r == 2 && k == 7) continue;  // lost
      send(lcm, channel::odometry(r), OdometryRecord{u, r, now[r][0], now[r][1], now[r][2], h[r]});
      v[static_cast<std::size_t>(r)] = now[static_cast<std::size_t>(r)];
    }
    const bool ranged = k < 10 || k > 40;
    const RobotPair p = pairs[static_cast<std::size_t>(k) % pairs.size()];
    const double range = 2.0 + 0.01 * k;
    if (ranged) send(lcm, "RANGE", RangeRecord{u, p.a, p.b, range});
    bus.handle_pending();
    est.poll(later);  // a step without a range (or without robot 2) closes when its wait runs out
    bus.handle_pending();
    if (k > 0) reference->predict(v, 0.01);
    if (ranged) reference->update(p, range, h);
    const auto e = rec.get<swarm_estimate_t>("SWARM_ESTIMATE");
    ASSERT_EQ(e.size(), static_cast<std::size_t>(k) + 1);
    const SwarmEstimateRecord got = to_record(e.back());
    for (int f = 1; f < 3; ++f) {
      ASSERT_EQ(got.followers[static_cast<std::size_t>(f - 1)].x, reference->state(f)) << k;
      ASSERT_EQ(got.followers[static_cast<std::size_t>(f - 1)].P, reference->covariance(f)) << k;
    }
  }
  const auto rep = est.report();
  EXPECT_EQ(rep["held_odometry"]["2"].get<long>(), 1);
  EXPECT_EQ(rep["held_odometry"]["1"].get<long>(), 0);
  EXPECT_EQ(rep["estimates_without_range"].get<long>(), 31);
  EXPECT_EQ(rep["range_outages"].get<long>(), 1);
  EXPECT_NEAR(rep["longest_range_gap_s"].get<double>(), 0.31, 1e-9);
  EXPECT_EQ(rep["closed_by_wait"].get<long>(), 32);  // 31 without a range, 1 without robot 2
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("no range"), std::string::npos);
  EXPECT_NE(lines[1].find("ranges back"), std::string::npos);
}

TEST(SwarmLive, ControllerDropsBadEstimatesAndFailsSafe) {
  const LoadedConfig cfg = swarm_config(4, "all", "joint", 10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"SWARM_COMMAND", "CONTROLLER_STATUS"});
  ControllerNodeOptions opt;
  opt.seed = 5;
  opt.estimate_timeout_s = 0.05;
  opt.failsafe_period_s = 0.01;
  SwarmControllerNode ctl(bus, cfg, opt);
  auto estimate = [](std::int64_t u, int followers) {
    SwarmEstimateRecord e;
    e.utime = u;
    e.estimator = "joint";
    for (int k = 1; k <= followers; ++k) {
      FollowerEstimate f;
      f.robot = k;
      f.x = State(1.0 * k, 0.5, 0.1);
      f.P = Covariance::Identity() * 0.1;
      e.followers.push_back(f);
    }
    return e;
  };
  auto poll = [&] {
    bus.handle_pending();
    ctl.poll(WallClock::now());
    bus.handle_pending();
  };
  send(lcm, "SWARM_ESTIMATE", estimate(0, 3));
  poll();
  ASSERT_EQ(rec.count("SWARM_COMMAND"), 1u);
  SwarmRandomController reference(cfg.config.random, 4, cfg.config.trial.dt, 5);
  EXPECT_EQ(to_record(rec.get<swarm_command_t>("SWARM_COMMAND")[0]).velocity, reference.command(0));

  SwarmEstimateRecord bad = estimate(10000, 3);
  bad.followers[1].P(1, 2) = NAN;
  send(lcm, "SWARM_ESTIMATE", bad);
  send(lcm, "SWARM_ESTIMATE", estimate(10000, 2));  // a swarm of three
  send_bytes(lcm, "SWARM_ESTIMATE", {1, 2, 3, 4, 5, 6, 7, 8, 9});
  send(lcm, "SWARM_ESTIMATE", estimate(0, 3));  // the same time again: stale
  poll();
  EXPECT_EQ(rec.count("SWARM_COMMAND"), 1u);
  EXPECT_EQ(at(ctl.counts().invalid, "SWARM_ESTIMATE"), 2);
  EXPECT_EQ(at(ctl.counts().malformed, "SWARM_ESTIMATE"), 1);
  EXPECT_EQ(at(ctl.counts().stale, "SWARM_ESTIMATE"), 1);
  EXPECT_FALSE(ctl.failsafe_active());

  // No estimate for longer than the timeout: zero for every robot, repeated.
  const auto t0 = WallClock::now();
  ctl.poll(t0 + 100ms);
  EXPECT_TRUE(ctl.failsafe_active());
  ctl.poll(t0 + 105ms);  // within the period: nothing new
  ctl.poll(t0 + 120ms);
  bus.handle_pending();
  const auto cmds = rec.get<swarm_command_t>("SWARM_COMMAND");
  const auto status = rec.get<controller_status_t>("CONTROLLER_STATUS");
  ASSERT_EQ(cmds.size(), 3u);
  ASSERT_EQ(status.size(), 2u);
  const std::vector<BodyVelocity> zero(4, BodyVelocity::Zero());
  EXPECT_EQ(to_record(cmds[1]).velocity, zero);
  EXPECT_EQ(to_record(cmds[2]).velocity, zero);
  EXPECT_EQ(cmds[1].utime, 0);
  EXPECT_EQ(status[0].termination, "FAILSAFE_NO_ESTIMATE");
  EXPECT_EQ(ctl.report()["failsafe_episodes"].get<long>(), 1);

  // Estimates again: the baseline's commands of that step (its draws made over the gap).
  send(lcm, "SWARM_ESTIMATE", estimate(2'000'000, 3));
  poll();
  EXPECT_FALSE(ctl.failsafe_active());
  const auto after = rec.get<swarm_command_t>("SWARM_COMMAND");
  ASSERT_EQ(after.size(), 4u);
  EXPECT_EQ(after[3].utime, 2'000'000);
  EXPECT_EQ(to_record(after[3]).velocity, reference.command(200));
}

// The NMPC node: a command and a CONTROLLER_STATUS for each estimate it answers, the plan of
// the runner the trial uses given the same estimates and steps; an estimate whose followers are
// not 1..M-1 in order is dropped as invalid; the failsafe's status names the NMPC.
TEST(SwarmLive, NmpcControllerAnswersWithTheTrialsPlanAndAStatus) {
  const LoadedConfig cfg = swarm_config(3, "all", "joint", 10.0);
  LcmBus bus("memq://");
  lcm::LCM& lcm = bus.native();
  Recorder rec(lcm, {"SWARM_COMMAND", "CONTROLLER_STATUS"});
  ControllerNodeOptions opt;
  opt.controller = "nmpc";
  opt.estimate_timeout_s = 0.05;
  opt.failsafe_period_s = 0.01;
  SwarmControllerNode ctl(bus, cfg, opt);
  SwarmControllerRunner reference("nmpc", cfg.config, 3, 1);
  auto estimate = [](std::int64_t u) {
    SwarmEstimateRecord e;
    e.utime = u;
    e.estimator = "joint";
    for (int k = 1; k <= 2; ++k) {
      FollowerEstimate f;
      f.robot = k;
      f.x = State(1.5 * k, -0.5 * k, 0.2 * k);
      f.P = Covariance::Identity() * (0.3 / k);
      e.followers.push_back(f);
    }
    return e;
  };
  auto poll = [&] {
    bus.handle_pending();
    ctl.poll(WallClock::now());
    bus.handle_pending();
  };
  send(lcm, "SWARM_ESTIMATE", estimate(0));
  poll();
  send(lcm, "SWARM_ESTIMATE", estimate(10'000));
  send(lcm, "SWARM_ESTIMATE", estimate(30'000));  // supersedes the one before: step 3 is answered
  poll();
  SwarmEstimateRecord swapped = estimate(40'000);
  std::swap(swapped.followers[0], swapped.followers[1]);
  send(lcm, "SWARM_ESTIMATE", swapped);
  poll();
  const auto cmds = rec.get<swarm_command_t>("SWARM_COMMAND");
  const auto status = rec.get<controller_status_t>("CONTROLLER_STATUS");
  ASSERT_EQ(cmds.size(), 2u);
  ASSERT_EQ(status.size(), 2u);
  EXPECT_EQ(to_record(cmds[0]).velocity, reference.command(estimate(0), 0, 0.0));
  EXPECT_EQ(to_record(cmds[1]).velocity, reference.command(estimate(30'000), 3, 0.03));
  EXPECT_EQ(cmds[1].utime, 30'000);
  EXPECT_EQ(cmds[1].controller, "nmpc");
  EXPECT_EQ(status[1].utime, 30'000);
  EXPECT_EQ(status[1].controller, "nmpc");
  EXPECT_EQ(status[1].iterations, reference.status().iterations);
  EXPECT_EQ(status[1].cost, reference.status().cost);
  EXPECT_GT(status[1].solve_ms, 0.0);
  EXPECT_GT(status[1].iterations, 0);
  EXPECT_EQ(ctl.report()["superseded"].get<long>(), 1);
  EXPECT_EQ(at(ctl.counts().invalid, "SWARM_ESTIMATE"), 1);  // the swapped followers
  EXPECT_GT(ctl.report()["solve_ms_max"].get<double>(), 0.0);

  const auto t0 = WallClock::now();
  ctl.poll(t0 + 100ms);
  bus.handle_pending();
  const auto after = rec.get<controller_status_t>("CONTROLLER_STATUS");
  ASSERT_EQ(after.size(), 3u);
  EXPECT_EQ(after[2].termination, "FAILSAFE_NO_ESTIMATE");
  EXPECT_EQ(after[2].controller, "nmpc");
  EXPECT_EQ(to_record(rec.get<swarm_command_t>("SWARM_COMMAND")[2]).velocity,
            std::vector<BodyVelocity>(3, BodyVelocity::Zero()));
}

TEST(SwarmLive, NodesRefuseWhatTheSwarmCannotDo) {
  LcmBus bus("memq://");
  const LoadedConfig pair = load_config_text("trial:\n  duration: 1\n", "test");
  EXPECT_THROW(SwarmSimNode(bus, pair, SimNodeOptions{}), std::invalid_argument);
  EXPECT_THROW(SwarmEstimatorNode(bus, pair.config, EstimatorNodeOptions{}), std::invalid_argument);
  EXPECT_THROW(SwarmControllerNode(bus, pair, ControllerNodeOptions{}), std::invalid_argument);
  const LoadedConfig swarm = swarm_config(3, "all", "joint", 1.0);
  ControllerNodeOptions pid;
  pid.controller = "pid";
  try {
    SwarmControllerNode ctl(bus, swarm, pid);
    ADD_FAILURE() << "an unknown controller was accepted for a swarm";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'pid'"), std::string::npos) << e.what();
  }
  SimNodeOptions yaw;
  yaw.relative_yaw = 1.0;
  EXPECT_THROW(SwarmSimNode(bus, swarm, yaw), std::invalid_argument);
}

}  // namespace
}  // namespace obsloc
