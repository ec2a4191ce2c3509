// The swarm (Swarm I): ranging pairs and their schedule, the follower-follower range model,
// the swarm simulator and random baseline, the joint and star estimators.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include "lcm_messages.hpp"
#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/io/swarm_flight_log.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/event_log.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/control/swarm_random_controller.hpp"
#include "obsloc/estimation/joint_swarm_estimator.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/swarm.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace obsloc {
namespace {

LoadedConfig swarm_config(int robots, const std::string& pairs, const std::string& estimator,
                          double duration = 40.0) {
  return load_config_text("trial:\n  duration: " + std::to_string(duration) + "\nsim:\n  robots: " +
                              std::to_string(robots) + "\n  range_pairs: " + pairs +
                              "\nestimator:\n  swarm: " + estimator + "\n",
                          "test");
}

std::vector<SwarmTrialResult> swarm_trials(const LoadedConfig& cfg, int n) {
  std::vector<SwarmTrialResult> out;
  for (int s = 0; s < n; ++s) {
    TrialSpec spec;
    spec.seed = 1000 + static_cast<std::uint64_t>(s);
    out.push_back(run_swarm_trial(cfg, spec));
  }
  return out;
}

TEST(Swarm, RangingPairsAllAndStar) {
  EXPECT_EQ(ranging_pairs(2, "all"), (std::vector<RobotPair>{{0, 1}}));
  EXPECT_EQ(ranging_pairs(2, "star"), (std::vector<RobotPair>{{0, 1}}));
  EXPECT_EQ(ranging_pairs(4, "all").size(), 6u);
  EXPECT_EQ(ranging_pairs(4, "star"), (std::vector<RobotPair>{{0, 1}, {0, 2}, {0, 3}}));
  EXPECT_EQ(ranging_pairs(3, "all"), (std::vector<RobotPair>{{0, 1}, {0, 2}, {1, 2}}));
  EXPECT_THROW(ranging_pairs(1, "all"), std::invalid_argument);
  EXPECT_THROW(ranging_pairs(9, "all"), std::invalid_argument);
  EXPECT_THROW(ranging_pairs(3, "ring"), std::invalid_argument);
}

TEST(Swarm, ConfigRefusesAnImpossibleSwarm) {
  for (const char* bad : {"sim:\n  robots: 9\n", "sim:\n  robots: 1\n", "sim:\n  robots: 2.5\n",
                          "sim:\n  range_pairs: ring\n", "estimator:\n  swarm: both\n"}) {
    try {
      load_config_text(bad, "bad.yaml");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("bad.yaml"), std::string::npos) << what;
      EXPECT_TRUE(what.find("sim.robots") != std::string::npos ||
                  what.find("sim.range_pairs") != std::string::npos ||
                  what.find("estimator.swarm") != std::string::npos) << what;
    }
  }
  EXPECT_EQ(swarm_config(8, "star", "star").config.sim.robots, 8);
}

TEST(Swarm, RangeScheduleGivesEveryPairItsShareInTurn) {
  const RangeSchedule one({{0, 1}}, 3);  // the pair: a range every third step, as today
  for (int step = 1; step <= 30; ++step) {
    EXPECT_EQ(one.at(step).has_value(), step % 3 == 0) << step;
  }
  const auto pairs = ranging_pairs(5, "all");
  const RangeSchedule s(pairs, 2);
  std::map<std::pair<int, int>, int> count;
  std::optional<RobotPair> previous;
  for (int step = 1; step <= 2 * 10 * 7; ++step) {
    const auto p = s.at(step);
    ASSERT_EQ(p.has_value(), step % 2 == 0);
    if (!p) continue;
    ++count[{p->a, p->b}];
    if (previous) {
      EXPECT_FALSE(*p == *previous) << "a pair ranged twice in a row";
    }
    previous = p;
  }
  ASSERT_EQ(count.size(), 10u);
  for (const auto& [pair, n] : count) EXPECT_EQ(n, 7) << pair.first << "-" << pair.second;
  EXPECT_EQ(*s.at(2), (RobotPair{0, 1}));
  EXPECT_EQ(*s.at(20), (RobotPair{3, 4}));
  EXPECT_EQ(*s.at(22), (RobotPair{0, 1}));
}

TEST(Swarm, FollowerRangeJacobianMatchesNumericalDifferences) {
  const State xk(1.2, -0.7, 0.3), xl(-0.4, 2.1, -1.1);
  const double dh = 0.35, eps = 1e-6;
  const FollowerRangeJacobian J = follower_range_jacobian(xk, xl, dh);
  for (int i = 0; i < 3; ++i) {
    State kp = xk, km = xk, lp = xl, lm = xl;
    kp[i] += eps;
    km[i] -= eps;
    lp[i] += eps;
    lm[i] -= eps;
    EXPECT_NEAR(J.wrt_k[i], (follower_range_model(kp, xl, dh) - follower_range_model(km, xl, dh)) / (2 * eps), 1e-8);
    EXPECT_NEAR(J.wrt_l[i], (follower_range_model(xk, lp, dh) - follower_range_model(xk, lm, dh)) / (2 * eps), 1e-8);
  }
  // The distance is the world one: |p_0l - p_0k| with the height difference.
  EXPECT_NEAR(follower_range_model(xk, xl, dh), std::sqrt(1.6 * 1.6 + 2.8 * 2.8 + dh * dh), 1e-12);
  const FollowerRangeJacobian zero = follower_range_jacobian(xk, xk, 0.0);
  EXPECT_TRUE(zero.wrt_k.isZero() && zero.wrt_l.isZero());
}

TEST(Swarm, SimulatorRangesAreTheTrueDistancesAndFollowersStartApart) {
  SimParams p;
  p.range_noise_std = 0.0;
  p.velocity_noise_std = 0.0;
  p.yaw_rate_noise_std = 0.0;
  p.init_position_half_width = 0.3;  // crowded: the separation must be enforced
  const RangeSchedule schedule(ranging_pairs(5, "all"), 1);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SwarmSimulator sim(p, 5, schedule, 0.1, seed);
    for (int a = 0; a < 5; ++a)
      for (int b = a + 1; b < 5; ++b) {
        const auto& pa = sim.poses()[static_cast<std::size_t>(a)];
        const auto& pb = sim.poses()[static_cast<std::size_t>(b)];
        EXPECT_GE(std::hypot(pa.x - pb.x, pa.y - pb.y), 0.1) << seed;
      }
    std::vector<BodyVelocity> u(5, BodyVelocity(0.3, -0.2, 0.1));
    for (int step = 0; step < 25; ++step) {
      const SwarmMeasurements m = sim.step(u);
      ASSERT_TRUE(m.range_pair);
      EXPECT_NEAR(m.range, sim.true_range(*m.range_pair), 1e-12);
      if (m.range_pair->a == 0) {  // a 0-k range is eq. 2 on follower k's relative truth
        EXPECT_NEAR(m.range, range_model(sim.relative_truth(m.range_pair->b), 0.0), 1e-9);
      }
    }
  }
}

TEST(Swarm, RandomBaselineForTwoRobotsDrawsWhatThePairBaselineDraws) {
  const RandomParams params;
  RandomController pair(params, 0.01, 7);
  SwarmRandomController swarm(params, 2, 0.01, 7);
  ControllerStatus status;
  for (std::int64_t step = 0; step < 1000; step += 7) {
    ControllerInput in;
    in.step = step;
    const Input u = pair.command(in, status);
    const auto& v = swarm.command(step);
    EXPECT_EQ(pair_input(v[0], v[1]), u) << step;
  }
}

TEST(Swarm, JointCovarianceStaysSymmetricPositiveDefinite) {
  EstimatorParams est;
  EkfParams ekf;
  JointSwarmEstimator joint(4, est, ekf);
  SimParams p;
  SwarmSimulator sim(p, 4, RangeSchedule(ranging_pairs(4, "all"), 1), 0.1, 3);
  SwarmRandomController ctl(RandomParams{}, 4, 0.01, 3);
  for (std::int64_t k = 0; k < 3000; ++k) {
    const SwarmMeasurements m = sim.step(ctl.command(k));
    joint.predict(m.velocities, 0.01);
    if (m.range_pair) joint.update(*m.range_pair, m.range, m.heights);
  }
  for (int k = 1; k < 4; ++k) EXPECT_TRUE(joint.joined(k)) << k;
  const Eigen::MatrixXd& P = joint.joint_covariance();
  EXPECT_LT((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().minCoeff(), 0.0);
  // robot 0's odometry noise is in every follower: the joint filter holds cross-covariances
  const double cross = P.block<3, 3>(0, 3).cwiseAbs().maxCoeff();
  EXPECT_GT(cross, 1e-6);
}

TEST(Swarm, SameSeedSameTrialAndAnUnknownControllerIsRefused) {
  const LoadedConfig cfg = swarm_config(3, "all", "joint", 10.0);
  TrialSpec spec;
  spec.seed = 5;
  const auto a = to_json(run_swarm_trial(cfg, spec)), b = to_json(run_swarm_trial(cfg, spec));
  auto strip = [](nlohmann::ordered_json j) { j.erase("wall_s"); return j; };
  EXPECT_EQ(strip(a), strip(b));
  spec.controller = "hover";
  EXPECT_THROW(run_swarm_trial(cfg, spec), std::invalid_argument);
}

// A swarm trial's log: every channel, every step, in the schedule's pairs; its last estimate
// and truth are the trial's; the swarm messages survive the round trip through LCM exactly.
TEST(Swarm, LogHoldsEveryRobotsMessagesAndTheTrialsEstimates) {
  const LoadedConfig cfg = swarm_config(4, "all", "joint", 2.0);
  TrialSpec spec;
  spec.seed = 9;
  spec.log_path = testing::TempDir() + "swarm_log_test.lcmlog";
  const SwarmTrialResult result = run_swarm_trial(cfg, spec);
  EventLogReader reader(spec.log_path);
  std::map<std::string, long> count;
  std::vector<RobotPair> ranged;
  std::optional<SwarmEstimateRecord> last_estimate;
  std::optional<SwarmTruthRecord> last_truth;
  EventLogEvent ev;
  while (reader.next(ev)) {
    ++count[ev.channel];
    if (ev.channel == channel::kRange) {
      range_t m;
      ASSERT_TRUE(decode_message(ev.data.data(), ev.data.size(), m));
      ASSERT_EQ(invalid_reason(m), "");
      ranged.push_back({m.from_robot, m.to_robot});
    } else if (ev.channel == channel::kSwarmEstimate) {
      swarm_estimate_t m;
      ASSERT_TRUE(decode_message(ev.data.data(), ev.data.size(), m));
      ASSERT_EQ(invalid_reason(m), "");
      last_estimate = to_record(m);
    } else if (ev.channel == channel::kSwarmGroundTruth) {
      swarm_truth_t m;
      ASSERT_TRUE(decode_message(ev.data.data(), ev.data.size(), m));
      ASSERT_EQ(invalid_reason(m), "");
      last_truth = to_record(m);
    }
  }
  EXPECT_FALSE(reader.truncated());
  EXPECT_EQ(count[channel::kTrialMeta], 1);
  for (const std::string ch : {"SWARM_COMMAND", "ODOMETRY_I", "ODOMETRY_J", "ODOMETRY_J2", "ODOMETRY_J3", "RANGE"}) {
    EXPECT_EQ(count[ch], 200) << ch;
  }
  EXPECT_EQ(count[channel::kSwarmEstimate], 201);
  EXPECT_EQ(count[channel::kSwarmGroundTruth], 201);
  const auto pairs = ranging_pairs(4, "all");
  ASSERT_EQ(ranged.size(), 200u);
  for (std::size_t n = 0; n < ranged.size(); ++n) EXPECT_EQ(ranged[n], pairs[n % pairs.size()]) << n;
  ASSERT_TRUE(last_estimate && last_truth);
  EXPECT_EQ(last_estimate->estimator, "joint");
  ASSERT_EQ(last_estimate->followers.size(), 3u);
  ASSERT_EQ(last_truth->poses.size(), 4u);
  for (int k = 1; k < 4; ++k) {  // the final error is what the metrics saw
    const Eigen::Vector3d e = last_estimate->followers[static_cast<std::size_t>(k - 1)].x -
                              last_truth->relative[static_cast<std::size_t>(k - 1)];
    EXPECT_LT(std::abs(e[0]), 10.0);
    EXPECT_EQ(last_estimate->followers[static_cast<std::size_t>(k - 1)].robot, k);
  }
  EXPECT_EQ(result.ranges, 200);
  // Round trip of a record with every field set.
  SwarmEstimateRecord r{123, "star", {}};
  for (int k = 1; k < 4; ++k) {
    FollowerEstimate f;
    f.robot = k;
    f.x = State(0.1 * k, -0.2 * k, 0.3);
    f.P = Covariance::Identity() * k + Covariance::Constant(0.01);
    f.hypotheses = 10 + k;
    f.joined = k % 2 == 0;
    r.followers.push_back(f);
  }
  const swarm_estimate_t m = to_message(r);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  swarm_estimate_t back;
  ASSERT_TRUE(decode_message(bytes.data(), bytes.size(), back));
  const SwarmEstimateRecord b = to_record(back);
  ASSERT_EQ(b.followers.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(b.followers[k].x, r.followers[k].x);
    EXPECT_EQ(b.followers[k].P, r.followers[k].P);
    EXPECT_EQ(b.followers[k].hypotheses, r.followers[k].hypotheses);
    EXPECT_EQ(b.followers[k].joined, r.followers[k].joined);
  }
  back.x[1] = std::nan("");
  EXPECT_EQ(invalid_reason(back), "non-finite state");
  back.x[1] = 0.0;
  back.robot[0] = 9;
  EXPECT_EQ(invalid_reason(back), "follower id not in 1..7");
  range_t self = to_message(RangeRecord{0, 2, 2, 1.0});
  EXPECT_EQ(invalid_reason(self), "range not between two robots 0..7");
}

// Replaying a swarm trial's log gives the trial's results bit for bit (the same estimates at
// every step: the metrics depend on all of them).
TEST(Swarm, ReplayOfALogEqualsTheInProcessTrial) {
  for (const char* kind : {"joint", "star"}) {
    const LoadedConfig cfg = swarm_config(4, "all", kind, 10.0);
    TrialSpec spec;
    spec.seed = 21;
    spec.log_path = testing::TempDir() + "swarm_replay_" + kind + ".lcmlog";
    const SwarmTrialResult trial = run_swarm_trial(cfg, spec);
    ASSERT_TRUE(is_swarm_lcm_log(spec.log_path));
    const SwarmFlightLog log = read_swarm_lcm_log(spec.log_path);
    EXPECT_EQ(log.robots, 4);
    EXPECT_EQ(log.samples.size(), 1001u);
    const SwarmReplayOutput out = run_swarm_replay(log, cfg, testing::TempDir() + "swarm_replayed.lcmlog");
    ASSERT_TRUE(out.result);
    auto strip = [](nlohmann::ordered_json j) { j.erase("wall_s"); return j; };
    EXPECT_EQ(strip(to_json(*out.result)), strip(to_json(trial))) << kind;
    // A config for another swarm size is refused, naming both.
    EXPECT_THROW(run_swarm_replay(log, swarm_config(5, "all", kind, 10.0), ""), std::invalid_argument);
  }
}

// The what-if controller of a swarm replay runs as the trial runs it: over an NMPC trial's log
// (and a random one's) it commands at every sample what the trial commanded there (the trial
// does not command at its final estimate; the what-if does), with a solver report for each
// NMPC command; an unknown controller is refused.
TEST(Swarm, ReplayWhatIfCommandsWhatTheTrialCommanded) {
  for (const char* controller : {"nmpc", "random"}) {
    const LoadedConfig cfg = swarm_config(3, "all", "joint", 2.0);
    TrialSpec spec;
    spec.controller = controller;
    spec.seed = 7;
    spec.log_path = testing::TempDir() + "swarm_whatif_trial_" + controller + ".lcmlog";
    run_swarm_trial(cfg, spec);
    const SwarmFlightLog log = read_swarm_lcm_log(spec.log_path);
    SwarmReplayOptions options;
    options.whatif_controller = controller;
    options.seed = 99;  // unused: the log's TRIAL_META has the trial's seed
    const std::string replayed = testing::TempDir() + "swarm_whatif_replay_" + controller + ".lcmlog";
    const SwarmReplayOutput out = run_swarm_replay(log, cfg, replayed, options);

    std::map<std::string, std::vector<std::vector<std::uint8_t>>> trial_log, replay_log;
    for (auto* m : {&trial_log, &replay_log}) {
      EventLogReader reader(m == &trial_log ? spec.log_path : replayed);
      EventLogEvent ev;
      while (reader.next(ev)) (*m)[ev.channel].push_back(ev.data);
    }
    auto commands = [](const std::vector<std::vector<std::uint8_t>>& raw) {
      std::vector<SwarmCommandRecord> v;
      for (const auto& b : raw) {
        swarm_command_t m;
        EXPECT_TRUE(decode_message(b.data(), b.size(), m));
        v.push_back(to_record(m));
      }
      return v;
    };
    const auto flown = commands(trial_log[channel::kSwarmCommand]);
    const auto whatif = commands(replay_log[channel::kWhatIfSwarmCommand]);
    ASSERT_EQ(flown.size(), 200u) << controller;
    ASSERT_EQ(whatif.size(), 201u) << controller;  // one per sample
    for (std::size_t k = 0; k < flown.size(); ++k) {
      ASSERT_EQ(whatif[k].utime, flown[k].utime) << controller << " " << k;
      ASSERT_EQ(whatif[k].velocity, flown[k].velocity) << controller << " step " << k;
      ASSERT_EQ(whatif[k].controller, controller);
    }
    EXPECT_EQ(replay_log.count(channel::kSwarmCommand), 0u);  // the flown ones are not copied
    const auto& w = out.report["whatif"];
    EXPECT_EQ(w["commands"].get<long>(), 201);
    EXPECT_EQ(w["seed"]["value"].get<std::uint64_t>(), 7u);
    if (std::string(controller) == "nmpc") {
      ASSERT_EQ(replay_log[channel::kWhatIfControllerStatus].size(), 201u);
      controller_status_t last;
      const auto& b = replay_log[channel::kWhatIfControllerStatus].back();
      ASSERT_TRUE(decode_message(b.data(), b.size(), last));
      EXPECT_GT(last.iterations, 0);
      EXPECT_EQ(w["solve_ms"]["count"].get<long>(), 201);
      EXPECT_GT(w["solve_ms"]["max"].get<double>(), 0.0);
    } else {
      EXPECT_EQ(replay_log.count(channel::kWhatIfControllerStatus), 0u);
    }
  }
  SwarmReplayOptions pid;
  pid.whatif_controller = "pid";
  EXPECT_THROW(run_swarm_replay(read_swarm_lcm_log(testing::TempDir() + "swarm_whatif_trial_nmpc.lcmlog"),
                                swarm_config(3, "all", "joint", 2.0), "", pid),
               std::invalid_argument);
}

// Over fixed seeds, with every pair sharing the slots: the joint estimator, which fuses the
// follower-follower ranges, converges in at least as many trials as independent star
// filters (which cannot use them), faster on average, and is more accurate.
TEST(Swarm, JointBeatsStarFiltersOnTheSameAllPairsSchedule) {
  const auto joint = swarm_trials(swarm_config(5, "all", "joint"), 12);
  const auto star = swarm_trials(swarm_config(5, "all", "star"), 12);
  auto converged = [](const std::vector<SwarmTrialResult>& v) {
    return std::count_if(v.begin(), v.end(), [](const SwarmTrialResult& r) { return r.converged; });
  };
  auto mean_t = [](const std::vector<SwarmTrialResult>& v) {  // never converged: 40 s
    double s = 0.0;
    for (const auto& r : v) s += r.t_conv_slowest.value_or(40.0);
    return s / static_cast<double>(v.size());
  };
  auto rmse = [](const std::vector<SwarmTrialResult>& v) {
    double s = 0.0;
    for (const auto& r : v) s += r.rmse_pooled[0] * r.rmse_pooled[0] + r.rmse_pooled[1] * r.rmse_pooled[1];
    return std::sqrt(s / static_cast<double>(v.size()));
  };
  std::printf("joint: %ld converged, mean t %.2f s, rmse %.4f m; star: %ld, %.2f s, %.4f m\n",
              converged(joint), mean_t(joint), rmse(joint), converged(star), mean_t(star), rmse(star));
  EXPECT_GE(converged(joint), converged(star));
  EXPECT_LT(mean_t(joint), 0.9 * mean_t(star));
  EXPECT_LT(rmse(joint), 0.9 * rmse(star));
}

}  // namespace
}  // namespace obsloc
