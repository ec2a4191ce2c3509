// The observability-maximizing NMPC (paper section 3) as a controller: closed loops, the
// warm start, the fallback, the reported costs. Its residuals: test_nmpc_costs.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "obsloc/io/config.hpp"
#include "obsloc/control/nmpc.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

Config default_config() { return load_config(std::nullopt).config; }

// A closed loop where the controller sees the true relative state (no estimator), to test
// the controller alone.
struct TruthLoop {
  Config c;
  Simulator sim;
  Task task;
  TruthLoop(const Config& config, const Pose& pi, const Pose& pj)
      : c(config), sim(config.sim, pi, pj, 1), task(config.task) {}
  template <typename F>
  void run(Controller& ctrl, int steps, F&& each) {
    ControllerStatus status;
    for (int k = 0; k < steps; ++k) {
      ControllerInput in;
      in.step = k;
      in.t = k * c.trial.dt;
      in.estimate = sim.relative_truth();
      in.covariance = Covariance::Identity() * 1e-3;
      in.task = task.active() ? &task : nullptr;
      const Input u = ctrl.command(in, status);
      each(k, in, u, status);
      sim.step(u);
    }
  }
};

Pose pose(double x, double y, double yaw) { return Pose{x, y, yaw, 1.0}; }

TEST(Nmpc, WithoutObservabilityItTracksAConstantFormation) {
  Config c = default_config();
  c.nmpc.w_O = 0.0;
  c.task.scenario = "formation";
  c.task.circle_start = 1e9;
  TruthLoop loop(c, pose(0, 0, 0), pose(2.5, -1.5, 0.8));
  NmpcController ctrl(c.nmpc, c.trial.dt);
  loop.run(ctrl, 600, [](int, const ControllerInput&, const Input&, const ControllerStatus&) {});
  const State x = loop.sim.relative_truth();
  EXPECT_LT((x.head<2>() - c.task.formation).norm(), 0.05) << x.transpose();
}

TEST(Nmpc, InputBoundsAreNeverExceeded) {
  Config c = default_config();
  TrialSpec spec;
  spec.controller = "nmpc";
  spec.seed = 4;
  LoadedConfig l = load_config_text("trial:\n  duration: 10.0\n", "test");
  const TrialResult r = run_trial(l, spec);
  EXPECT_LE(r.max_abs_input, c.nmpc.v_max);
  EXPECT_GT(r.max_abs_input, 0.5 * c.nmpc.v_max);  // it does fly
  // 8f is a stiff penalty: a few centimetres at worst in the plans (0.03-0.05 m on this trial).
  EXPECT_LT(r.max_violation_position, 0.1);
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// Along the flown motion, over fixed seeds, |f_O| (eq. 6) under the NMPC is larger than
// under the random baseline: in the median, and most in the weak tail (10th percentile),
// which is what J_O (eq. 10) penalizes.
TEST(Nmpc, FlownObservabilityBeatsTheRandomBaseline) {
  const Config c = default_config();
  std::vector<double> f[2];
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    // Starts inside the box of 8f, the relative yaw drawn.
    Rng rng(seed);
    const Pose pj = pose(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
    for (int which = 0; which < 2; ++which) {
      TruthLoop loop(c, pose(0, 0, 0), pj);
      NmpcController nmpc(c.nmpc, c.trial.dt);
      RandomController random(c.random, c.trial.dt, seed);
      Controller& ctrl = which == 0 ? static_cast<Controller&>(nmpc) : random;
      loop.run(ctrl, 1000, [&](int, const ControllerInput& in, const Input& u, const ControllerStatus&) {
        f[which].push_back(std::abs(f_O(in.estimate, to_planar(u))));
      });
    }
  }
  EXPECT_GT(quantile(f[0], 0.5), 1.5 * quantile(f[1], 0.5));
  EXPECT_GT(quantile(f[0], 0.1), 2.0 * quantile(f[1], 0.1));
}

TEST(Nmpc, SafeDistanceHoldsFromAStartPointTwoMetresApart) {
  Config c = default_config();
  for (double yaw : {0.0, 1.7, -2.5}) {
    TruthLoop loop(c, pose(0, 0, 0), pose(0.2, 0.0, yaw));
    NmpcController ctrl(c.nmpc, c.trial.dt);
    double min_d = 1e9;
    loop.run(ctrl, 1000, [&](int, const ControllerInput& in, const Input&, const ControllerStatus&) {
      min_d = std::min(min_d, in.estimate.head<2>().norm());
    });
    EXPECT_GE(min_d, c.nmpc.d_safe) << "relative yaw " << yaw;
  }
}

// From a relative position outside the 8f box (a converged estimate, so 8c does not
// saturate it), the pair flies back into the box about as fast as robot i alone could.
TEST(Nmpc, APairOutsideThePositionBoxFliesBackIntoIt) {
  const Config c = default_config();
  for (const Pose& j : {pose(9.0, 0.0, 0.4), pose(-6.0, 7.0, -2.0), pose(1.0, -8.0, 2.8)}) {
    TruthLoop loop(c, pose(0, 0, 0), j);
    NmpcController ctrl(c.nmpc, c.trial.dt);
    int back = -1;
    loop.run(ctrl, 400, [&](int k, const ControllerInput& in, const Input&, const ControllerStatus&) {
      if (back < 0 && in.estimate.head<2>().cwiseAbs().maxCoeff() <= c.nmpc.p_max + 0.1) back = k;
    });
    // 5 m to win back at robot i's 2 m/s is 2.5 s; allow 4 s.
    EXPECT_GE(back, 0) << "robot j starting at " << j.x << ", " << j.y << " is not back after 4 s";
  }
}

// One warm-started iteration (the shifted previous plan) must reach a plan at least as
// good as three iterations from the cold initial guess, at the same states. (Measured on
// this loop: >= 90 % of steps against 1-3 cold iterations; against 5 cold iterations 57 %
// with J_O on f_O / d^2, the default, and >= 90 % with eq. 10's f_O.)
TEST(Nmpc, WarmStartCutsIterations) {
  Config c = default_config();
  const Simulator start(c.sim, 2);
  TruthLoop loop(c, start.pose_i(), start.pose_j());
  NmpcController warm(c.nmpc, c.trial.dt);  // one iteration per step
  NmpcParams cold_params = c.nmpc;
  cold_params.max_iterations = 3;
  int better = 0, compared = 0;
  loop.run(warm, 80, [&](int k, const ControllerInput& in, const Input&, const ControllerStatus& s) {
    if (k < 20) return;  // past the start-up
    NmpcController cold(cold_params, c.trial.dt);
    ControllerStatus cs;
    ControllerInput first = in;
    first.step = 0;
    cold.command(first, cs);
    ++compared;
    better += s.cost <= cs.cost ? 1 : 0;
  });
  EXPECT_GE(better, compared * 9 / 10) << better << " of " << compared;
}

// The line-search settings reach Ceres: from the same warm starts, the default (quadratic,
// 4 step sizes), cubic interpolation, one step size and no line search take different
// steps (a setting dropped on the way would give equal plans), and each returns a usable plan.
TEST(Nmpc, LineSearchSettingsChangeTheSteps) {
  Config c = default_config();
  const Simulator start(c.sim, 2);
  TruthLoop loop(c, start.pose_i(), start.pose_j());
  NmpcController drive(c.nmpc, c.trial.dt);
  ASSERT_EQ(c.nmpc.line_search_interpolation, "quadratic");
  ASSERT_EQ(c.nmpc.line_search_iterations, 4);
  NmpcParams cubic = c.nmpc, one = c.nmpc, none = c.nmpc;
  cubic.line_search_interpolation = "cubic";
  one.line_search_iterations = 1;
  none.line_search_iterations = 0;
  const NmpcParams* settings[4] = {&c.nmpc, &cubic, &one, &none};
  const char* names[4] = {"default", "cubic", "1 step size", "none"};
  std::vector<Eigen::Vector3d> x;
  std::vector<Eigen::Vector4d> u;
  int differ[4] = {0, 0, 0, 0}, steps = 0;
  loop.run(drive, 60, [&](int k, const ControllerInput& in, const Input&, const ControllerStatus&) {
    if (k >= 10) {  // the same warm start (the previous plan) for all settings
      std::vector<Eigen::Vector4d> plans[4];
      for (int i = 0; i < 4; ++i) {
        NmpcController ctrl(*settings[i], c.trial.dt);
        ctrl.set_plan(x, u, k - 1);
        const NmpcController::SolveReport r = ctrl.solve_at(in, /*shift=*/true);
        ASSERT_TRUE(r.ok) << "step " << k << " setting " << names[i] << ": " << r.termination;
        EXPECT_TRUE(std::isfinite(r.cost) && r.cost > 0.0) << "step " << k << " " << names[i];
        plans[i] = ctrl.planned_inputs();
        differ[i] += plans[i] != plans[0] ? 1 : 0;
      }
      ++steps;
    }
    x = drive.planned_states();
    u = drive.planned_inputs();
  });
  for (int i = 1; i < 4; ++i) EXPECT_GT(differ[i], 0) << names[i] << ", of " << steps << " steps";
}

TEST(Nmpc, FailedSolveFallsBackAndTheRunCompletes) {
  const Config c = default_config();
  NmpcController ctrl(c.nmpc, c.trial.dt);
  ControllerStatus status;
  Input previous = Input::Zero();
  for (int k = 0; k < 100; ++k) {
    ControllerInput in;
    in.step = k;
    in.t = k * c.trial.dt;
    in.estimate = State(2.0, 1.0, 0.5);
    const bool poisoned = k >= 40 && k < 46;
    if (poisoned) in.estimate[0] = std::nan("");
    const Input u = ctrl.command(in, status);
    ASSERT_TRUE(u.allFinite()) << "step " << k;
    ASSERT_LE(u.cwiseAbs().maxCoeff(), c.nmpc.v_max);
    EXPECT_EQ(status.fallback, poisoned) << "step " << k;
    if (poisoned) {
      EXPECT_FALSE(status.termination.empty());
    }
    previous = u;
  }
  EXPECT_EQ(status.solver_failures, 6);
  EXPECT_GT(previous.cwiseAbs().maxCoeff(), 0.1);  // it recovered and flies again
}

// The paper's example trial: robot i's yaw 0, robot j's 1.7 rad. Seed 1 is documented in
// the README as obsloc's example; the estimator and the controller must converge on x, y, psi.
TEST(Nmpc, PaperExampleConvergesOnAllThreeAxes) {
  TrialSpec spec;
  spec.controller = "nmpc";
  spec.seed = 1;
  spec.relative_yaw = 1.7;
  const TrialResult r = run_trial(load_config(std::nullopt), spec);
  EXPECT_TRUE(r.metrics.converged_all());
  for (int a = 0; a < 3; ++a) {
    ASSERT_TRUE(r.metrics.axis[a].t_conv.has_value()) << "axis " << a;
    EXPECT_LT(*r.metrics.axis[a].t_conv, 20.0) << "axis " << a;
  }
  EXPECT_EQ(r.solver_failures, 0);
}

// The warm start moves the plan by the whole stages elapsed since it was made (delta_t =
// 0.02 s is two control steps of 0.01 s): one stage at every other step, none in between,
// the last input held. Seen through the fallback, which flies the warm start as it is.
TEST(Nmpc, WarmStartMovesThePlanByTheElapsedStages) {
  const Config c = default_config();
  ASSERT_DOUBLE_EQ(c.nmpc.dt, 2.0 * c.trial.dt);
  NmpcController ctrl(c.nmpc, c.trial.dt);
  const int n = c.nmpc.horizon;
  std::vector<Eigen::Vector3d> x(n + 1, Eigen::Vector3d(1.0, 1.0, 0.0));
  std::vector<Eigen::Vector4d> u(n);
  for (int k = 0; k < n; ++k) u[k] = Eigen::Vector4d::Constant(-1.0 + 2.0 * k / n);
  ctrl.set_plan(x, u, /*step=*/9);
  ControllerInput in;
  in.estimate = State(std::nan(""), 0.0, 0.0);  // forces the fallback
  ControllerStatus status;
  auto expect_moved_by = [&](int stages, const char* what) {
    const auto& planned = ctrl.planned_inputs();
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(planned[k], u[std::min(n - 1, k + stages)]) << what << ", stage " << k;
    }
  };
  in.step = 10;  // 5 stages elapsed at step 10, 4 at step 9
  ctrl.command(in, status);
  ASSERT_TRUE(status.fallback);
  expect_moved_by(1, "step 10");
  in.step = 11;  // still 5 stages
  ctrl.command(in, status);
  expect_moved_by(1, "step 11");
  in.step = 14;  // two estimates missed: 7 stages, two more
  ctrl.command(in, status);
  expect_moved_by(3, "step 14");
}

// With zero iterations Ceres returns its starting point, so the plan is the warm start:
// by default the previous plan's states moved with its inputs and translated to start at
// the new x_0, their gaps (8b) kept, the new last stage following the held input; with
// `roll_out` the states integrated from x_0.
TEST(Nmpc, WarmStartStatesAreThePreviousPlanMovedOrRolledOut) {
  const Config c = default_config();
  ASSERT_EQ(c.nmpc.warm_start_states, "shift");
  const int n = c.nmpc.horizon;
  std::vector<Eigen::Vector3d> x(n + 1);
  std::vector<Eigen::Vector4d> u(n, Eigen::Vector4d(0.5, -0.5, 1.0, 0.25));
  for (int k = 0; k <= n; ++k) x[k] = Eigen::Vector3d(1.0 + 0.01 * k * k, -1.0 + 0.03 * k, 0.7);
  ControllerInput in;
  in.step = 10;  // one stage after the plan of step 9
  in.estimate = State(1.2, -0.9, 0.7);
  in.covariance = Covariance::Identity() * 0.01;
  for (bool shift : {true, false}) {
    NmpcParams p = c.nmpc;
    p.warm_start_states = shift ? "shift" : "roll_out";
    NmpcController ctrl(p, c.trial.dt);
    ctrl.set_max_iterations(0);
    ctrl.set_plan(x, u, /*step=*/9);
    const NmpcController::SolveReport r = ctrl.solve_at(in, /*shift=*/true);
    ASSERT_TRUE(r.ok) << r.termination;
    const auto& s = ctrl.planned_states();
    EXPECT_EQ(s[0].head<2>(), in.estimate.head<2>());
    const double cs = std::cos(0.7), sn = std::sin(0.7);
    const Eigen::Vector2d f(cs * 1.0 - sn * 0.25 - 0.5, sn * 1.0 + cs * 0.25 + 0.5);
    // Moved by one stage and translated to start at x_0 (x_1 of the old plan is now x_0).
    const Eigen::Vector2d delta = in.estimate.head<2>() - x[1].head<2>();
    for (int k = 1; k <= n; ++k) {
      const Eigen::Vector2d expected =
          shift ? (k < n ? Eigen::Vector2d(x[k + 1].head<2>() + delta)
                         : Eigen::Vector2d(x[n].head<2>() + delta + f * p.dt))
                : Eigen::Vector2d(in.estimate.head<2>() + f * p.dt * k);
      EXPECT_NEAR((s[k].head<2>() - expected).norm(), 0.0, 1e-12)
          << (shift ? "shift" : "roll_out") << ", stage " << k;
    }
  }
}

// Between two moves of the plan (every other control step: a stage is two) the states are
// translated to the new x_0; kept where they were, the first stage would have to cover in
// 0.02 s what the pair flew in 0.01 s, and the one iteration would answer with a jolt in
// u_0 at every other step (measured: 0.22-0.27 m/s a step on campaign trials, vs 0.03).
TEST(Nmpc, CommandsDoNotAlternateBetweenControlSteps) {
  const Config c = default_config();
  const Pose starts[3][2] = {{pose(0, 0, 0), pose(2.5, -1.5, 0.8)},
                             {pose(0, 0, 0), pose(-1.0, 3.0, -2.0)},
                             {pose(0, 0, 0), pose(3.5, 2.0, 2.5)}};
  for (const auto& start : starts) {
    TruthLoop loop(c, start[0], start[1]);
    NmpcController ctrl(c.nmpc, c.trial.dt);
    Input last = Input::Zero();
    double rate = 0.0;
    int n = 0;
    loop.run(ctrl, 400, [&](int k, const ControllerInput&, const Input& u, const ControllerStatus&) {
      if (k >= 100) {  // past the start-up
        rate += (to_planar(u) - to_planar(last)).cwiseAbs().mean();
        ++n;
      }
      last = u;
    });
    EXPECT_LT(rate / n, 0.1) << "mean |u_k - u_k-1| per coordinate, m/s";
  }
}

// The mechanism the shifted states remove. Campaign seed 11, trial 9: with the states rolled
// out every step, each single iteration moves the rolled-out plan (which leaves the 8f box)
// back into it by opening dynamics gaps, and the next roll-out undoes it; the pair parks at
// the box's corner with a tenth of the converged |f_O| for 30 s, and the estimate drifts.
// Moving the states keeps the iterate, and the pair circles inside the box. With the line
// search it was found with (cubic, 20 step sizes; this closed loop is chaotic, and with the
// default line search the rolled-out trial happens not to reach the corner).
TEST(Nmpc, ShiftedStatesKeepTheSingleIterationFromParkingInACorner) {
  LoadedConfig shift = load_config(std::nullopt);
  ASSERT_EQ(shift.config.nmpc.warm_start_states, "shift");
  shift.config.nmpc.line_search_interpolation = "cubic";
  shift.config.nmpc.line_search_iterations = 20;
  LoadedConfig roll = shift;
  roll.config.nmpc.warm_start_states = "roll_out";
  TrialSpec spec;
  spec.controller = "nmpc";
  spec.seed = 16757054370369989266ULL;
  const TrialResult a = run_trial(shift, spec), b = run_trial(roll, spec);
  const double rmse_shift = std::hypot(a.metrics.axis[0].rmse_last, a.metrics.axis[1].rmse_last);
  const double rmse_roll = std::hypot(b.metrics.axis[0].rmse_last, b.metrics.axis[1].rmse_last);
  EXPECT_TRUE(a.metrics.converged_all());
  EXPECT_LT(rmse_shift, 0.1);
  EXPECT_GT(rmse_roll, 0.25);
}

// CONTROLLER_STATUS.cost_observability is J_O of the returned plan in the form the solver
// minimizes: w_O (a_O / (|f_O / d^k| + eps_O))^2 summed over the stages.
TEST(Nmpc, StatusReportsTheObservabilityCostTheSolverMinimizes) {
  for (int power : {0, 2}) {
    Config c = default_config();
    c.nmpc.observability_distance_power = power;
    NmpcController ctrl(c.nmpc, c.trial.dt);
    ControllerInput in;
    in.estimate = State(2.0, -1.0, 0.7);
    ControllerStatus status;
    ctrl.command(in, status);
    double expected = 0.0;
    const auto& x = ctrl.planned_states();
    const auto& u = ctrl.planned_inputs();
    for (int k = 0; k < c.nmpc.horizon; ++k) {
      const State xk(x[k][0], x[k][1], in.estimate[2]);
      const double g = f_O(xk, u[k]) / std::pow(xk.head<2>().squaredNorm(), 0.5 * power);
      const double r = c.nmpc.a_O / (std::abs(g) + c.nmpc.eps_O);
      expected += c.nmpc.w_O * r * r;
    }
    EXPECT_NEAR(status.cost_observability, expected, 1e-9 * std::max(1.0, expected)) << "k = " << power;
  }
}
// One implementation per constraint: 8e is always Ceres bounds and 8f always the penalty, so
// the keys that chose another are gone and 8f's weight must be positive.
TEST(NmpcConfig, TheRemovedAlternativesAreRejected) {
  for (const char* text : {"nmpc:\n  input_bound_weight: 1.0\n", "nmpc:\n  input_bound_margin: 0.05\n",
                           "nmpc:\n  position_bound_weight: 0.0\n"}) {
    EXPECT_THROW(load_config_text(std::string(text), "test"), ConfigError) << text;
  }
  EXPECT_EQ(load_config_text(std::string("nmpc:\n  position_bound_weight: 100.0\n"), "test")
                .config.nmpc.position_bound_weight,
            100.0);
}

}  // namespace
}  // namespace obsloc
