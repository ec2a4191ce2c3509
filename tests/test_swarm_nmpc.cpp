// The swarm NMPC (core/control: swarm_nmpc.hpp and its private parts): its residuals'
// Jacobians, the safe distance between every two robots from a crowded start, the input box,
// closed-loop convergence against the random baseline, and the pair left to the pair's NMPC.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <ceres/gradient_checker.h>

#include "nmpc_ceres.hpp"
#include "nmpc_costs.hpp"
#include "nmpc_problem.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/control/swarm_nmpc.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/rng.hpp"
#include "swarm_nmpc_costs.hpp"

namespace obsloc {
namespace {

Config default_config() { return load_config(std::nullopt).config; }

// As tests/test_nmpc_costs.cpp: the analytic Jacobians against Ceres' Ridders differences,
// with steps that stay on the side of a hinge's kink each point is on.
void expect_jacobians_match(const ceres::CostFunction& f, std::vector<std::vector<double>> params,
                            const std::string& what, double step = 1e-6) {
  const std::vector<const ceres::Manifold*> euclidean(params.size(), nullptr);
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = step;
  const ceres::GradientChecker checker(&f, &euclidean, options);
  std::vector<const double*> blocks;
  for (const auto& p : params) blocks.push_back(p.data());
  if (checker.Probe(blocks.data(), 1e-5, nullptr)) return;
  auto* results = new ceres::GradientChecker::ProbeResults;  // left unfreed: see test_nmpc_costs.cpp
  checker.Probe(blocks.data(), 1e-5, results);
  ADD_FAILURE() << what << ": largest relative error " << results->maximum_relative_error
                << "\n" << results->error_log;
}

TEST(SwarmNmpcCosts, FollowerStageJacobiansMatchNumericDifferentiation) {
  Config c = default_config();
  c.task.scenario = "formation";
  const Task task(c.task, formation_slot_angle(2, 4));
  Rng rng(7);
  auto r = [&](double lo, double hi) { return rng.uniform(lo, hi); };
  int checked = 0;
  for (int trial = 0; trial < 30; ++trial) {
    NmpcProblem problem(c.nmpc);
    ControllerInput in;
    in.estimate = State(r(-3, 3), r(-3, 3), r(-3, 3));
    in.covariance = Covariance::Identity() * 1e-2;
    in.task = &task;
    problem.set_step(in);
    const FollowerStageCost stage(make_stage_cost(problem, 3));
    ASSERT_EQ(stage.parameter_block_sizes(), (std::vector<int>{2, 2, 2, 2}));
    std::vector<double> x{r(-3, 3), r(-3, 3)}, v0{r(-2, 2), r(-2, 2)}, vf{r(-2, 2), r(-2, 2)};
    // p_{k+1}: inside 8d's circle (active), far (inactive), or out of the box (8f active).
    const double angle = r(-M_PI, M_PI);
    const double radius = trial % 3 == 0 ? r(0.02, 0.09) : (trial % 3 == 1 ? r(1, 3) : r(4.5, 5.5));
    const std::vector<double> next{radius * std::cos(angle), radius * std::sin(angle)};
    // Away from f_O = 0 of the pair input [v_0, v_f], where |f_O| has its kink.
    const PlanarInput v(v0[0], v0[1], vf[0], vf[1]);
    if (std::abs(f_O(x[0], x[1], problem.data().R, v, nullptr)) < 1e-3) continue;
    expect_jacobians_match(stage, {x, v0, vf, next}, "follower stage, trial " + std::to_string(trial));
    ++checked;
    // The values are the pair stage's on the gathered pair input.
    const auto pair = make_stage_cost(problem, 3);
    const std::vector<double> pair_u{v[0], v[1], v[2], v[3]};
    std::vector<double> a(static_cast<std::size_t>(stage.num_residuals())), b(a.size());
    const double* swarm_blocks[4] = {x.data(), v0.data(), vf.data(), next.data()};
    const double* pair_blocks[3] = {x.data(), pair_u.data(), next.data()};
    ASSERT_TRUE(stage.Evaluate(swarm_blocks, a.data(), nullptr));
    ASSERT_TRUE(pair->Evaluate(pair_blocks, b.data(), nullptr));
    EXPECT_EQ(a, b);
  }
  EXPECT_GE(checked, 25);
}

TEST(SwarmNmpcCosts, FollowerSafeDistanceJacobiansAndValues) {
  Rng rng(11);
  auto r = [&](double lo, double hi) { return rng.uniform(lo, hi); };
  constexpr double kDSafe = 0.1, kWeight = 1e4;
  int active = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const int followers = 2 + trial % 6;
    // Each pair its own radius: robot 0's pairs 0.1 m, the follower pairs 0.1 m plus a margin.
    std::vector<double> radius(static_cast<std::size_t>(followers), kDSafe);
    for (int q = 0; q < followers * (followers - 1) / 2; ++q) radius.push_back(kDSafe + 0.01 * (q % 3));
    const FollowerSafeDistances d(followers, radius, kWeight);
    ASSERT_EQ(d.num_residuals(), followers + followers * (followers - 1) / 2);
    // Followers on a line, neighbours either inside the circle or well outside it.
    std::vector<std::vector<double>> p;
    double s = trial % 2 == 0 ? r(0.02, 0.05) : r(-2, 2);
    const double angle = r(-M_PI, M_PI);
    for (int f = 0; f < followers; ++f) {
      p.push_back({s * std::cos(angle) + r(-1e-3, 1e-3), s * std::sin(angle) + r(-1e-3, 1e-3)});
      s += (f + trial) % 2 == 0 ? r(0.02, 0.07) : r(0.3, 1.0);
    }
    expect_jacobians_match(d, p, "follower 8d, trial " + std::to_string(trial));
    std::vector<const double*> blocks;
    for (const auto& q : p) blocks.push_back(q.data());
    std::vector<double> res(static_cast<std::size_t>(d.num_residuals()));
    ASSERT_TRUE(d.Evaluate(blocks.data(), res.data(), nullptr));
    auto expect_row = [&](int row, double dist) {
      const double rad = radius[static_cast<std::size_t>(row)];
      const double expected = dist < rad ? std::sqrt(kWeight) * (rad - dist) : 0.0;
      EXPECT_NEAR(res[static_cast<std::size_t>(row)], expected, 1e-12);
      active += dist < rad ? 1 : 0;
    };
    int row = 0;
    for (int f = 0; f < followers; ++f, ++row) expect_row(row, std::hypot(p[f][0], p[f][1]));
    for (int a = 0; a < followers; ++a) {
      for (int b = a + 1; b < followers; ++b, ++row) {
        expect_row(row, std::hypot(p[b][0] - p[a][0], p[b][1] - p[a][1]));
      }
    }
  }
  EXPECT_GT(active, 10);
}

TEST(SwarmNmpcCosts, SmoothingJacobians) {
  Rng rng(5);
  std::vector<double> a(16), b(16);
  for (double& v : a) v = rng.uniform(-2, 2);
  for (double& v : b) v = rng.uniform(-2, 2);
  std::vector<double> a2(a.begin(), a.begin() + 2), b2(b.begin(), b.begin() + 2);
  expect_jacobians_match(InputSmoothingCost<2>(0.3), {a2, b2}, "J_U, one robot's velocity");
  expect_jacobians_match(InputSmoothingCost<16>(0.3), {a, b}, "J_U, 16 inputs");
}

NmpcStepData data_at(double psi) {
  NmpcStepData d;
  d.R = Rotation2d(psi);
  return d;
}

// J_O of the follower pair k-l is the pair's own J_O (ObservabilityCost) on the pair's
// relative state x_kl and input [v_k, v_l]; its Jacobians are Ceres' differences.
TEST(SwarmNmpcCosts, FollowerPairObservabilityIsThePairsOwnJ_OAndItsJacobians) {
  Rng rng(13);
  auto r = [&](double lo, double hi) { return rng.uniform(lo, hi); };
  constexpr double kA = 0.021, kEps = 0.001, kW = 1.3;
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const State x_0k(r(-3, 3), r(-3, 3), r(-3, 3)), x_0l(r(-3, 3), r(-3, 3), r(-3, 3));
    const NmpcStepData k = data_at(x_0k[2]), l = data_at(x_0l[2]);
    const std::vector<double> pk{x_0k[0], x_0k[1]}, pl{x_0l[0], x_0l[1]};
    const std::vector<double> vk{r(-2, 2), r(-2, 2)}, vl{r(-2, 2), r(-2, 2)};
    const PlanarInput v(vk[0], vk[1], vl[0], vl[1]);
    const State x_kl = follower_pair_state(x_0k, x_0l);
    if (std::abs(f_O(x_kl, v)) < 1e-3) continue;  // |f_O|'s kink
    const NmpcStepData kl = data_at(x_kl[2]);
    const std::vector<double> p_kl{x_kl[0], x_kl[1]}, u_kl{v[0], v[1], v[2], v[3]};
    for (int power : {0, 2, 3}) {
      const FollowerPairObservabilityCost cost(k, l, kA, kEps, kW, power);
      const std::string what = "trial " + std::to_string(trial) + ", f_O / d^" + std::to_string(power);
      expect_jacobians_match(cost, {pk, pl, vk, vl}, "follower-pair J_O, " + what);
      const ObservabilityCost pair(kl, kA, kEps, kW, power);
      double a = 0.0, b = 0.0;
      const double* blocks[4] = {pk.data(), pl.data(), vk.data(), vl.data()};
      const double* pair_blocks[2] = {p_kl.data(), u_kl.data()};
      ASSERT_TRUE(cost.Evaluate(blocks, &a, nullptr));
      ASSERT_TRUE(pair.Evaluate(pair_blocks, &b, nullptr));
      EXPECT_NEAR(a, b, 1e-9 * b) << what;
    }
    ++checked;
  }
  EXPECT_GE(checked, 35);
}

// The soft minimum of J_O over the pairs: its Jacobians; at p = 1 its residuals are the sum
// form's (the 0-f pairs' ObservabilityCost on [v_0, v_f] and the follower pairs'
// FollowerPairObservabilityCost); for any p its cost, ||c||_2p^2, lies between the largest
// pair term's square and n^(1/p) times it, and tends to the largest as p grows.
TEST(SwarmNmpcCosts, SoftMinOverPairsJacobiansSumAndMaximum) {
  Rng rng(17);
  auto r = [&](double lo, double hi) { return rng.uniform(lo, hi); };
  constexpr double kA = 0.021, kEps = 0.001, kW = 0.7;
  const double exponents[] = {1.0, 2.0, 4.0, 16.0, 64.0};
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int robots = 3 + trial % 6;
    const int followers = robots - 1;
    const std::string set = trial % 3 == 0 ? "star" : "all";
    const std::vector<RobotPair> pairs = ranging_pairs(robots, set);
    std::vector<NmpcStepData> data;
    std::vector<std::vector<double>> blocks;
    for (int f = 1; f < robots; ++f) {
      data.push_back(data_at(r(-3, 3)));
      blocks.push_back({r(-3, 3), r(-3, 3)});
    }
    for (int q = 0; q < robots; ++q) blocks.push_back({r(-2, 2), r(-2, 2)});
    std::vector<const NmpcStepData*> pointers;
    for (const auto& d : data) pointers.push_back(&d);
    std::vector<const double*> at;
    for (const auto& b : blocks) at.push_back(b.data());
    // Each pair's eq. 10 term through the sum form's residuals.
    std::vector<double> terms;
    bool near_kink = false;
    for (const RobotPair& q : pairs) {
      double t = 0.0;
      if (q.a == 0) {
        const std::vector<double> u{blocks[followers][0], blocks[followers][1],
                                    blocks[followers + q.b][0], blocks[followers + q.b][1]};
        const double* b2[2] = {at[q.b - 1], u.data()};
        ASSERT_TRUE(ObservabilityCost(data[q.b - 1], kA, kEps, kW, 2).Evaluate(b2, &t, nullptr));
        near_kink |= std::abs(f_O(blocks[q.b - 1][0], blocks[q.b - 1][1], data[q.b - 1].R,
                                  PlanarInput(u[0], u[1], u[2], u[3]), nullptr)) < 1e-3;
      } else {
        const double* b4[4] = {at[q.a - 1], at[q.b - 1], at[followers + q.a], at[followers + q.b]};
        ASSERT_TRUE(FollowerPairObservabilityCost(data[q.a - 1], data[q.b - 1], kA, kEps, kW, 2)
                        .Evaluate(b4, &t, nullptr));
        const PlanarInput v(b4[2][0], b4[2][1], b4[3][0], b4[3][1]);
        near_kink |= std::abs(f_O_kl(Eigen::Vector2d(b4[0][0], b4[0][1]), data[q.a - 1].R,
                                     Eigen::Vector2d(b4[1][0], b4[1][1]), data[q.b - 1].R, v,
                                     nullptr)) < 1e-3;
      }
      terms.push_back(t);
    }
    double sum2 = 0.0, largest = 0.0;
    for (double t : terms) {
      sum2 += t * t;
      largest = std::max(largest, t);
    }
    const double n = static_cast<double>(pairs.size());
    for (double p : exponents) {
      const SwarmObservabilitySoftMin soft(pointers, pairs, kA, kEps, kW, 2, p);
      ASSERT_EQ(soft.num_residuals(), static_cast<int>(pairs.size()));
      ASSERT_EQ(soft.parameter_block_sizes().size(), static_cast<std::size_t>(2 * robots - 1));
      std::vector<double> res(pairs.size());
      ASSERT_TRUE(soft.Evaluate(at.data(), res.data(), nullptr));
      double cost = 0.0;
      for (double x : res) cost += x * x;
      const double worst2 = largest * largest;
      const std::string what = "M = " + std::to_string(robots) + " " + set + ", p = " + std::to_string(p);
      EXPECT_GE(cost, worst2 * (1.0 - 1e-12)) << what;
      EXPECT_LE(cost, std::pow(n, 1.0 / p) * worst2 * (1.0 + 1e-12)) << what;
      if (p == 1.0) {
        for (std::size_t q = 0; q < pairs.size(); ++q) EXPECT_NEAR(res[q], terms[q], 1e-12 * terms[q]) << what;
        EXPECT_NEAR(cost, sum2, 1e-9 * sum2) << what;
      }
      if (p == 64.0) {
        EXPECT_LT(cost, 1.06 * worst2) << what;
      }
      // The Jacobians with a large eps_O: a pair's entries are weighted by (c_q /
      // ||c||_2p)^(2p - 1), and those of a pair far below the largest are under the
      // differences' absolute accuracy (1e-11 next to entries of 1e3) with eps_O = 0.001.
      if (!near_kink && p <= 4.0) {
        expect_jacobians_match(SwarmObservabilitySoftMin(pointers, pairs, kA, 10.0, kW, 2, p), blocks,
                               "soft-min J_O, " + what);
      }
    }
    checked += near_kink ? 0 : 1;
  }
  EXPECT_GE(checked, 30);
}

// The swarm flown on the controller's commands, the controller seeing the true relative
// states (no estimator): the controller alone.
struct SwarmTruthLoop {
  struct Robot {
    double x, y, yaw;
  };
  std::vector<Robot> robots;
  double min_distance = 1e9, max_abs_command = 0.0;
  int fallbacks = 0;
  // Per pair of robots (0-1, .., 1-2, ..), the sum over the steps of its eq. 10 term
  // squared, (a_O / (|f_O| / d^2 + eps_O))^2 with the default a_O, eps_O (eq. 6 of the truth
  // and the commands), and of the largest of them at each step (the least observable pair's).
  std::vector<double> pair_term;
  double worst_term = 0.0;

  // Robot b's pose in robot a's frame.
  State relative_pose(int a, int b) const {
    const Robot& o = robots[static_cast<std::size_t>(a)];
    const Robot& t = robots[static_cast<std::size_t>(b)];
    const double dx = t.x - o.x, dy = t.y - o.y;
    const double c = std::cos(o.yaw), s = std::sin(o.yaw);
    return State(c * dx + s * dy, -s * dx + c * dy, wrap_angle(t.yaw - o.yaw));
  }
  State relative(int f) const { return relative_pose(0, f); }
  void observe(const std::vector<BodyVelocity>& u) {
    const int M = static_cast<int>(robots.size());
    const std::vector<RobotPair> pairs = ranging_pairs(M, "all");
    const NmpcParams defaults;
    pair_term.resize(pairs.size(), 0.0);
    double worst = 0.0;
    for (std::size_t q = 0; q < pairs.size(); ++q) {
      const State x = relative_pose(pairs[q].a, pairs[q].b);
      const BodyVelocity& va = u[static_cast<std::size_t>(pairs[q].a)];
      const BodyVelocity& vb = u[static_cast<std::size_t>(pairs[q].b)];
      const double g = std::abs(f_O(x, PlanarInput(va[0], va[1], vb[0], vb[1]))) / x.head<2>().squaredNorm();
      const double c = defaults.a_O / (g + defaults.eps_O);
      pair_term[q] += c * c;
      worst = std::max(worst, c * c);
    }
    worst_term += worst;
  }
  void run(SwarmNmpcController& ctrl, double dt, int steps, const Task* task = nullptr) {
    ControllerStatus status;
    for (int k = 0; k < steps; ++k) {
      const auto u = ctrl.command(input(k, dt, task), status);
      fallbacks += status.fallback ? 1 : 0;
      advance(u, dt);
    }
  }
  SwarmControllerInput input(int k, double dt, const Task* task = nullptr) const {
    SwarmControllerInput in;
    in.step = k;
    in.t = k * dt;
    in.task = task;
    for (int f = 1; f < static_cast<int>(robots.size()); ++f) {
      in.estimates.push_back(relative(f));
      in.covariances.push_back(Covariance::Identity() * 1e-3);
    }
    return in;
  }
  // Every robot flies its command for dt; the distances and the pairs' terms recorded.
  void advance(const std::vector<BodyVelocity>& u, double dt) {
    const int M = static_cast<int>(robots.size());
    observe(u);
    for (int i = 0; i < M; ++i) {
      Robot& rb = robots[static_cast<std::size_t>(i)];
      const BodyVelocity& v = u[static_cast<std::size_t>(i)];
      max_abs_command = std::max(max_abs_command, v.head<2>().cwiseAbs().maxCoeff());
      const double c = std::cos(rb.yaw), s = std::sin(rb.yaw);
      rb.x += dt * (c * v[0] - s * v[1]);
      rb.y += dt * (s * v[0] + c * v[1]);
    }
    for (int a = 0; a < M; ++a) {
      for (int b = a + 1; b < M; ++b) {
        min_distance = std::min(min_distance, std::hypot(robots[b].x - robots[a].x,
                                                         robots[b].y - robots[a].y));
      }
    }
  }
};

// Robots 0.3 m apart in a row (and a ring), every relative yaw different: over 3 s of
// closed loop no two robots come closer than d_safe, and every command is inside 8e.
TEST(SwarmNmpc, SafeDistanceHoldsForEveryPairFromACrowdedStart) {
  const Config c = default_config();
  for (int M : {3, 5}) {
    for (int layout = 0; layout < 2; ++layout) {
      SwarmTruthLoop loop;
      for (int i = 0; i < M; ++i) {
        const double a = 2.0 * M_PI * i / M;
        const double ring = 0.3 / (2.0 * std::sin(M_PI / M));  // neighbours 0.3 m apart
        loop.robots.push_back(layout == 0 ? SwarmTruthLoop::Robot{0.3 * i, 0.0, 0.9 * i - 1.5}
                                          : SwarmTruthLoop::Robot{ring * std::cos(a), ring * std::sin(a),
                                                                  1.3 * i});
      }
      SwarmNmpcController ctrl(c.nmpc, M, c.trial.dt);
      loop.run(ctrl, c.trial.dt, 300);
      EXPECT_GE(loop.min_distance, c.nmpc.d_safe) << "M = " << M << ", layout " << layout;
      EXPECT_LE(loop.max_abs_command, c.nmpc.v_max) << "M = " << M;
      EXPECT_GT(loop.max_abs_command, 0.5 * c.nmpc.v_max) << "it flies";
      EXPECT_EQ(loop.fallbacks, 0);
    }
  }
}

// J_O over the follower pairs too lowers the follower pairs' eq. 10 terms along the closed
// loop (measured over these 3 starts: 23 to 290 times lower). M = 4, the controller seeing
// the truth, 4 s.
TEST(SwarmNmpc, FollowerPairTermsMakeTheFollowerPairsObservable) {
  auto fly = [](const std::string& pairs, const std::vector<SwarmTruthLoop::Robot>& start) {
    Config c = default_config();
    c.nmpc.swarm_observability_pairs = pairs;
    SwarmTruthLoop loop;
    loop.robots = start;
    SwarmNmpcController ctrl(c.nmpc, 4, c.trial.dt);
    loop.run(ctrl, c.trial.dt, 400);
    EXPECT_EQ(loop.fallbacks, 0);
    EXPECT_GE(loop.min_distance, c.nmpc.d_safe);
    return loop.pair_term[3] + loop.pair_term[4] + loop.pair_term[5];  // 1-2, 1-3, 2-3
  };
  const std::vector<std::vector<SwarmTruthLoop::Robot>> starts = {
      {{0, 0, 0}, {2.5, -1.5, 0.8}, {-1.0, 2.0, -2.0}, {0.5, -2.5, 2.5}},
      {{0, 0, 0}, {1.0, 1.0, 0.0}, {-1.5, 0.5, 1.0}, {0.5, -2.0, -1.0}},
      {{0.5, 0.5, 1.0}, {-2.0, 1.0, -0.5}, {2.0, 2.5, 2.0}, {-0.5, -1.5, 0.3}}};
  for (std::size_t s = 0; s < starts.size(); ++s) {
    const double star = fly("star", starts[s]), all = fly("all", starts[s]);
    std::cout << "start " << s << ": follower pairs' sum of squared eq. 10 terms, star " << star
              << ", all " << all << "\n";
    EXPECT_LT(all, 0.25 * star) << "start " << s;
  }
}

// At p = 1 the soft minimum's residuals are the sum form's, J_O moved out of the pair stages
// into one block a stage: the same problem, so the same solve up to rounding, and the same
// J_O reported (CONTROLLER_STATUS' cost_observability, through each form's residuals).
TEST(SwarmNmpc, SoftMinimumAtPOneSolvesTheSumFormsProblem) {
  for (int M : {3, 5, 8}) {
    std::vector<std::vector<BodyVelocity>> commands;
    std::vector<double> j_o;
    for (const std::string form : {"sum", "soft_min"}) {
      Config c = default_config();
      c.nmpc.swarm_observability_pairs = "all";
      c.nmpc.swarm_observability_form = form;
      c.nmpc.swarm_observability_p = 1.0;
      SwarmTruthLoop loop;
      for (int i = 0; i < M; ++i) loop.robots.push_back({1.1 * std::cos(2.0 * i), 1.7 * std::sin(1.3 * i), 0.7 * i});
      SwarmNmpcController ctrl(c.nmpc, M, c.trial.dt);
      SwarmControllerInput in;
      for (int f = 1; f < M; ++f) {
        in.estimates.push_back(loop.relative(f));
        in.covariances.push_back(Covariance::Identity() * 1e-3);
      }
      ControllerStatus status;
      for (int k = 0; k < 3; ++k) {
        in.step = k;
        commands.push_back(ctrl.command(in, status));
        EXPECT_FALSE(status.fallback);
        j_o.push_back(status.cost_observability);
      }
    }
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_GT(j_o[k], 0.0);
      EXPECT_NEAR(j_o[k + 3], j_o[k], 1e-6 * j_o[k]) << "M = " << M << ", step " << k;
      for (int r = 0; r < M; ++r) {
        EXPECT_LT((commands[k][static_cast<std::size_t>(r)] - commands[k + 3][static_cast<std::size_t>(r)]).norm(), 1e-8)
            << "M = " << M << ", step " << k << ", robot " << r;
      }
    }
  }
}

// The stagewise solver (StageLeastSquares) runs Ceres' iteration on the same problem: along
// a closed loop (the Ceres controller's commands flown), the stagewise controller is handed
// the Ceres controller's plan before every step (set_plan: the one-iteration closed loop
// amplifies rounding about 10-1000 times a step, so that two controllers on their own plans
// part after a few steps, whichever two solvers), and every step's commands, iterations and
// cost then agree with ceres::Solve's up to rounding; at M = 3, 5, 8, with the default J_O
// and with J_O over every pair as a soft minimum, the formation task, one iteration and
// more (the trust radius then moves between them), with and without the line search.
TEST(SwarmNmpc, StagewiseSolverTakesCeresStepsOnTheSameProblem) {
  struct Variant {
    std::string name;
    int robots, iterations, line_search;
    bool all_pairs, formation;
  };
  const std::vector<Variant> variants = {
      {"default M = 3", 3, 1, 4, false, false},    {"default M = 5", 5, 1, 4, false, false},
      {"default M = 8", 8, 1, 4, false, false},    {"3 iterations M = 5", 5, 3, 4, false, false},
      {"no line search M = 5", 5, 2, 0, false, false}, {"soft_min, formation M = 4", 4, 2, 4, true, true}};
  for (const Variant& v : variants) {
    Config c = default_config();
    c.nmpc.max_iterations = v.iterations;
    c.nmpc.line_search_iterations = v.line_search;
    if (v.all_pairs) {
      c.nmpc.swarm_observability_pairs = "all";
      c.nmpc.swarm_observability_form = "soft_min";
    }
    c.task.scenario = v.formation ? "formation" : "localize";
    const Task task(c.task);
    NmpcParams ceres_params = c.nmpc, stagewise_params = c.nmpc;
    ceres_params.swarm_solver = "ceres";
    stagewise_params.swarm_solver = "stagewise";
    SwarmNmpcController ceres(ceres_params, v.robots, c.trial.dt);
    SwarmNmpcController stagewise(stagewise_params, v.robots, c.trial.dt);
    SwarmTruthLoop loop;
    for (int i = 0; i < v.robots; ++i) {
      loop.robots.push_back({1.3 * std::cos(2.1 * i) + 0.2 * i, 1.6 * std::sin(1.4 * i), 0.8 * i - 1.0});
    }
    double worst_command = 0.0, worst_cost = 0.0;
    int iterations_differ = 0;
    for (int k = 0; k < 120; ++k) {
      const SwarmControllerInput in = loop.input(k, c.trial.dt, v.formation ? &task : nullptr);
      if (k > 0) {
        std::vector<std::vector<Eigen::Vector3d>> x;
        for (int f = 1; f < v.robots; ++f) x.push_back(ceres.planned_states(f));
        stagewise.set_plan(x, ceres.planned_inputs(), k - 1);
      }
      ControllerStatus sc, ss;
      const auto uc = ceres.command(in, sc);
      const auto us = stagewise.command(in, ss);
      ASSERT_FALSE(sc.fallback || ss.fallback) << v.name << ", step " << k;
      for (int r = 0; r < v.robots; ++r) {
        worst_command = std::max(worst_command, (uc[static_cast<std::size_t>(r)] - us[static_cast<std::size_t>(r)]).norm());
      }
      worst_cost = std::max(worst_cost, std::abs(ss.cost - sc.cost) / sc.cost);
      iterations_differ += ss.iterations != sc.iterations ? 1 : 0;
      loop.advance(uc, c.trial.dt);
    }
    EXPECT_LT(worst_command, 1e-5) << v.name << ": m/s";
    EXPECT_LT(worst_cost, 1e-6) << v.name;
    EXPECT_EQ(iterations_differ, 0) << v.name;
  }
}

TEST(SwarmNmpc, RefusesAnUnknownObservabilityForm) {
  Config c = default_config();
  c.nmpc.swarm_observability_pairs = "every";
  EXPECT_THROW(SwarmNmpcController(c.nmpc, 3, 0.01), std::invalid_argument);
  c = default_config();
  c.nmpc.swarm_observability_form = "min";
  EXPECT_THROW(SwarmNmpcController(c.nmpc, 3, 0.01), std::invalid_argument);
  c = default_config();
  c.nmpc.swarm_observability_p = 0.5;
  EXPECT_THROW(SwarmNmpcController(c.nmpc, 3, 0.01), std::invalid_argument);
}

// In the formation scenario with J_O off, each follower settles in its slot of the polygon.
TEST(SwarmNmpc, WithoutObservabilityFollowersTakeTheirPolygonSlots) {
  Config c = default_config();
  c.nmpc.w_O = 0.0;
  c.task.scenario = "formation";
  c.task.circle_start = 1e9;
  const Task task(c.task);
  const int M = 4;
  SwarmTruthLoop loop;
  loop.robots = {{0, 0, 0}, {2.5, -1.5, 0.8}, {-1.0, 2.0, -2.0}, {0.5, 0.5, 2.5}};
  SwarmNmpcController ctrl(c.nmpc, M, c.trial.dt);
  loop.run(ctrl, c.trial.dt, 600, &task);
  for (int f = 1; f < M; ++f) {
    const Eigen::Vector2d slot = Task(c.task, formation_slot_angle(f, M)).reference(0.0);
    EXPECT_LT((loop.relative(f).head<2>() - slot).norm(), 0.05) << "follower " << f;
  }
  EXPECT_GE(loop.min_distance, c.nmpc.d_safe);
}

TEST(SwarmNmpc, FormationSlotsAreARegularPolygon) {
  TaskParams p;
  p.formation = Eigen::Vector2d(1.0, 1.0);
  p.circle_start = 1e9;
  for (int M = 3; M <= kMaxRobots; ++M) {
    EXPECT_EQ(Task(p, formation_slot_angle(1, M)).reference(0.0), p.formation);
    for (int f = 1; f < M; ++f) {
      const Eigen::Vector2d a = Task(p, formation_slot_angle(f, M)).reference(0.0);
      const Eigen::Vector2d b = Task(p, formation_slot_angle(f % (M - 1) + 1, M)).reference(0.0);
      EXPECT_NEAR(a.norm(), std::sqrt(2.0), 1e-12);
      EXPECT_NEAR((b - a).norm(), 2.0 * std::sqrt(2.0) * std::sin(M_PI / (M - 1)), 1e-12);
    }
  }
}

LoadedConfig swarm_config(int robots, double duration) {
  return load_config_text("trial:\n  duration: " + std::to_string(duration) + "\nsim:\n  robots: " +
                              std::to_string(robots) + "\n",
                          "test");
}

TEST(SwarmNmpc, SameSeedSameTrialAndThePairIsNotASwarm) {
  const LoadedConfig cfg = swarm_config(3, 2.0);
  TrialSpec spec;
  spec.controller = "nmpc";
  spec.seed = 5;
  auto strip = [](nlohmann::ordered_json j) { j.erase("wall_s"); return j; };
  const auto a = strip(to_json(run_swarm_trial(cfg, spec)));
  EXPECT_EQ(a, strip(to_json(run_swarm_trial(cfg, spec))));
  EXPECT_EQ(a["controller"], "nmpc");
  EXPECT_THROW(SwarmNmpcController(default_config().nmpc, 2, 0.01), std::invalid_argument);
}

// M = 3 on fixed seeds, the default joint estimator: the NMPC converges every follower in
// every trial, sooner on average than the random baseline on the same truths and noise
// (measured: slowest follower 2.2 s vs 4.7 s on average), and no two robots come closer
// than d_safe in truth although the plan is made on the estimates (measured: 0.143 m at
// the closest; without 8d's margins from the covariances seed 1002 came to 0.054 m).
TEST(SwarmNmpc, ConvergesSoonerThanRandomAtThreeRobots) {
  const LoadedConfig cfg = swarm_config(3, 20.0);
  double nmpc_sum = 0.0, random_sum = 0.0;
  int nmpc_converged = 0, random_converged = 0;
  constexpr int kSeeds = 4;
  for (int s = 0; s < kSeeds; ++s) {
    TrialSpec spec;
    spec.seed = 1000 + static_cast<std::uint64_t>(s);
    spec.controller = "nmpc";
    const SwarmTrialResult n = run_swarm_trial(cfg, spec);
    spec.controller = "random";
    const SwarmTrialResult r = run_swarm_trial(cfg, spec);
    nmpc_converged += n.converged ? 1 : 0;
    random_converged += r.converged ? 1 : 0;
    nmpc_sum += n.t_conv_slowest.value_or(20.0);
    random_sum += r.t_conv_slowest.value_or(20.0);
    EXPECT_GE(n.min_distance, cfg.config.nmpc.d_safe) << "seed " << spec.seed;
  }
  EXPECT_EQ(nmpc_converged, kSeeds);
  EXPECT_LT(nmpc_sum, 0.8 * random_sum) << "NMPC mean " << nmpc_sum / kSeeds << " s, random "
                                        << random_sum / kSeeds << " s";
}

}  // namespace
}  // namespace obsloc
