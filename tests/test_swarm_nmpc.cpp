// The swarm NMPC (core/control: swarm_nmpc.hpp and its private parts): its residuals'
// Jacobians, the safe distance between every two robots from a crowded start, the input box,
// closed-loop convergence against the random baseline, and the pair left to the pair's NMPC.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

// The swarm flown on the controller's commands, the controller seeing the true relative
// states (no estimator): the controller alone.
struct SwarmTruthLoop {
  struct Robot {
    double x, y, yaw;
  };
  std::vector<Robot> robots;
  double min_distance = 1e9, max_abs_command = 0.0;
  int fallbacks = 0;

  State relative(int f) const {
    const Robot& o = robots[0];
    const double dx = robots[f].x - o.x, dy = robots[f].y - o.y;
    const double c = std::cos(o.yaw), s = std::sin(o.yaw);
    return State(c * dx + s * dy, -s * dx + c * dy, wrap_angle(robots[f].yaw - o.yaw));
  }
  void run(SwarmNmpcController& ctrl, double dt, int steps, const Task* task = nullptr) {
    const int M = static_cast<int>(robots.size());
    ControllerStatus status;
    for (int k = 0; k < steps; ++k) {
      SwarmControllerInput in;
      in.step = k;
      in.t = k * dt;
      in.task = task;
      for (int f = 1; f < M; ++f) {
        in.estimates.push_back(relative(f));
        in.covariances.push_back(Covariance::Identity() * 1e-3);
      }
      const auto u = ctrl.command(in, status);
      fallbacks += status.fallback ? 1 : 0;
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
