// SwarmNmpcController::set_plan (swarm_nmpc.hpp): a second controller handed the first one's
// plan solves from the same warm start, so that a benchmark can compare solver settings on the
// closed loop's own problems (tools/bench/obsloc_bench.cpp --robots).
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "obsloc/control/swarm_nmpc.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace obsloc {
namespace {

struct SwarmPlan {
  std::vector<std::vector<Eigen::Vector3d>> x;
  std::vector<Eigen::VectorXd> u;
};

SwarmPlan plan_of(const SwarmNmpcController& c) {
  SwarmPlan p;
  for (int f = 1; f < c.robots(); ++f) p.x.push_back(c.planned_states(f));
  p.u = c.planned_inputs();
  return p;
}

// The number of entries that differ at all (bit for bit; the plans are finite).
int entries_differing(const SwarmPlan& a, const SwarmPlan& b) {
  int n = 0;
  for (std::size_t f = 0; f < a.x.size(); ++f) {
    for (std::size_t k = 0; k < a.x[f].size(); ++k) n += static_cast<int>((a.x[f][k].array() != b.x[f][k].array()).count());
  }
  for (std::size_t k = 0; k < a.u.size(); ++k) n += static_cast<int>((a.u[k].array() != b.u[k].array()).count());
  return n;
}

// One closed loop (swarm simulator, all-pairs ranging, the configured swarm estimator, the
// controller at robot 0): at every 7th step a second controller is handed the plan the
// first one had before that step and solves at the same input; its plan equals the first
// one's, bit for bit. The check can fail: the same second controller without set_plan (its
// own, older plan) ends up elsewhere.
void expect_set_plan_reproduces_the_solve(Config cfg, int M, const std::string& scenario) {
  cfg.task.scenario = scenario;
  const Task task(cfg.task);
  const RangeSchedule schedule(ranging_pairs(M, "all"), cfg.sim.range_period_steps);
  SwarmSimulator sim(cfg.sim, M, schedule, cfg.nmpc.d_safe, 5);
  const auto estimator = make_swarm_estimator(cfg.estimator.swarm, M, cfg.estimator, cfg.ekf);
  SwarmNmpcController nmpc(cfg.nmpc, M, cfg.trial.dt);
  SwarmNmpcController replay(cfg.nmpc, M, cfg.trial.dt);
  SwarmNmpcController stale(cfg.nmpc, M, cfg.trial.dt);
  ControllerStatus status;
  int compared = 0, stale_differs = 0;
  for (int k = 0; k < 120; ++k) {
    SwarmControllerInput in;
    in.step = k;
    in.t = k * cfg.trial.dt;
    in.task = task.active() ? &task : nullptr;
    for (int f = 1; f < M; ++f) {
      in.estimates.push_back(estimator->state(f));
      in.covariances.push_back(estimator->covariance(f));
    }
    const SwarmPlan before = plan_of(nmpc);
    const auto u = nmpc.command(in, status);
    ASSERT_FALSE(status.fallback) << "step " << k;
    if (k > 0 && k % 7 == 0) {
      replay.set_plan(before.x, before.u, k - 1);
      const NmpcSolveReport r = replay.solve_at(in, /*shift=*/true);
      ASSERT_TRUE(r.ok);
      EXPECT_EQ(entries_differing(plan_of(replay), plan_of(nmpc)), 0) << "M = " << M << ", step " << k;
      EXPECT_EQ(r.cost, status.cost) << "M = " << M << ", step " << k;
      // J_O reads each follower's pair view of the inputs, which solve_at leaves as they were
      // before the solve (command() refreshes them); handing the plan back refreshes them,
      // as obsloc_bench does.
      const SwarmPlan solved = plan_of(replay);
      replay.set_plan(solved.x, solved.u, k);
      EXPECT_EQ(replay.plan_observability_cost(), status.cost_observability) << "M = " << M << ", step " << k;
      stale.solve_at(in, /*shift=*/true);
      stale_differs += entries_differing(plan_of(stale), plan_of(nmpc)) > 0 ? 1 : 0;
      ++compared;
    }
    const SwarmMeasurements m = sim.step(u);
    estimator->predict(m.velocities, cfg.trial.dt);
    if (m.range_pair) estimator->update(*m.range_pair, m.range, m.heights);
  }
  EXPECT_EQ(compared, 17);
  EXPECT_EQ(stale_differs, compared) << "without set_plan the solves differ";
}

TEST(SwarmNmpcSetPlan, SolvingFromAHandedPlanReproducesTheControllersOwnSolve) {
  const Config cfg = load_config(std::nullopt).config;
  expect_set_plan_reproduces_the_solve(cfg, 3, "localize");
  expect_set_plan_reproduces_the_solve(cfg, 5, "localize");
  expect_set_plan_reproduces_the_solve(cfg, 4, "formation");
}

// The plan handed in right after set_plan is the plan the controller holds (and J_O of it).
TEST(SwarmNmpcSetPlan, TheHandedPlanIsThePlan) {
  const Config cfg = load_config(std::nullopt).config;
  SwarmNmpcController a(cfg.nmpc, 4, cfg.trial.dt);
  SwarmPlan p = plan_of(a);
  for (std::size_t f = 0; f < p.x.size(); ++f) {
    for (std::size_t k = 0; k < p.x[f].size(); ++k) p.x[f][k] << 0.5 + 0.01 * k, -1.0 + 0.3 * f, 0.2 * f;
  }
  for (std::size_t k = 0; k < p.u.size(); ++k) p.u[k].setConstant(0.1 * static_cast<double>(k % 5) - 0.2);
  a.set_plan(p.x, p.u, 3);
  EXPECT_EQ(entries_differing(plan_of(a), p), 0);
}

TEST(SwarmNmpcSetPlan, RefusesAPlanOfAnotherShapeOrNotFinite) {
  const Config cfg = load_config(std::nullopt).config;
  SwarmNmpcController a(cfg.nmpc, 3, cfg.trial.dt);
  const SwarmPlan good = plan_of(a);
  SwarmPlan p = good;
  p.x.pop_back();
  EXPECT_THROW(a.set_plan(p.x, p.u, 0), std::invalid_argument);
  p = good;
  p.u.pop_back();
  EXPECT_THROW(a.set_plan(p.x, p.u, 0), std::invalid_argument);
  p = good;
  p.u[4] = Eigen::VectorXd::Zero(4);  // the pair's 4, not 2M = 6
  EXPECT_THROW(a.set_plan(p.x, p.u, 0), std::invalid_argument);
  p = good;
  p.x[1].pop_back();
  EXPECT_THROW(a.set_plan(p.x, p.u, 0), std::invalid_argument);
  p = good;
  p.x[0][7][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(a.set_plan(p.x, p.u, 0), std::invalid_argument);
  p = good;
  p.u[2][5] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(a.set_plan(p.x, p.u, 0), std::invalid_argument);
  // A refused plan leaves the controller's plan as it was.
  EXPECT_EQ(entries_differing(plan_of(a), good), 0);
}

}  // namespace
}  // namespace obsloc
