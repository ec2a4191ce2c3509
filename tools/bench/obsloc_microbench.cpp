// obsloc_microbench: Google Benchmark timings of the hot pieces of a control step.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/ekf_bank.hpp"
#include "obsloc/control/nmpc.hpp"
#include "obsloc/control/swarm_nmpc.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/control/swarm_random_controller.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace {

const obsloc::Config& config() {
  static const obsloc::Config c = obsloc::load_config(std::nullopt).config;
  return c;
}

void BM_fO(benchmark::State& state) {
  const obsloc::State x(1.5, -0.7, 0.4);
  const obsloc::PlanarInput v(0.8, -1.2, 1.5, 0.3);
  Eigen::Matrix<double, 1, 7> g;
  for (auto _ : state) benchmark::DoNotOptimize(obsloc::f_O(x, v, &g));
}
BENCHMARK(BM_fO);

// One EKF step (prediction + range update) on the random baseline's motion.
void BM_EkfStep(benchmark::State& state) {
  const auto& c = config();
  obsloc::Simulator sim(c.sim, 1);
  obsloc::RelativeEkf ekf(c.ekf);
  const obsloc::Measurements m = sim.step(obsloc::to_input(obsloc::PlanarInput(1, 0.5, -0.5, 1)));
  for (auto _ : state) {
    ekf.predict(m.velocities, c.trial.dt);
    benchmark::DoNotOptimize(ekf.update(obsloc::range_measurement(m.range, 0.0, ekf.params())));
  }
}
BENCHMARK(BM_EkfStep);

// One step of the 64-hypothesis bank, right after its start (the most hypotheses).
template <class Bank>
void BM_BankStep(benchmark::State& state) {
  const auto& c = config();
  obsloc::Simulator sim(c.sim, 1);
  const obsloc::Measurements m = sim.step(obsloc::to_input(obsloc::PlanarInput(1, 0.5, -0.5, 1)));
  for (auto _ : state) {
    state.PauseTiming();
    Bank bank(c.estimator, c.ekf);
    bank.update(obsloc::range_measurement(m.range, 0.0, c.ekf));
    state.ResumeTiming();
    bank.predict(m.velocities, c.trial.dt);
    benchmark::DoNotOptimize(bank.update(obsloc::range_measurement(m.range, 0.0, c.ekf)));
  }
}
BENCHMARK_TEMPLATE(BM_BankStep, obsloc::EkfBank);
// The same with odometry-bias states in every filter (ekf.bias_states).
BENCHMARK_TEMPLATE(BM_BankStep, obsloc::BiasEkfBank);

// The swarm estimator over a whole 40-s random-motion trial (shared all-pairs ranging at
// 100 Hz), per 10-ms step: the start (every follower's 64-hypothesis bank) included.
// Arg: M robots. The "per_step" counter is the mean time of one step.
void swarm_estimator_trial(benchmark::State& state, const char* kind) {
  const auto& c = config();
  const int M = static_cast<int>(state.range(0));
  const obsloc::RangeSchedule schedule(obsloc::ranging_pairs(M, "all"), c.sim.range_period_steps);
  obsloc::SwarmSimulator sim(c.sim, M, schedule, c.nmpc.d_safe, 1);
  obsloc::SwarmRandomController controller(c.random, M, c.trial.dt, 1);
  std::vector<obsloc::SwarmMeasurements> steps;
  for (int k = 0; k < c.trial.steps(); ++k) steps.push_back(sim.step(controller.command(k)));
  for (auto _ : state) {
    const auto estimator = obsloc::make_swarm_estimator(kind, M, c.estimator, c.ekf);
    for (const auto& m : steps) {
      estimator->predict(m.velocities, c.trial.dt);
      if (m.range_pair) benchmark::DoNotOptimize(estimator->update(*m.range_pair, m.range, m.heights));
    }
  }
  state.counters["per_step"] = benchmark::Counter(
      static_cast<double>(steps.size()), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
void BM_SwarmEstimatorJoint(benchmark::State& state) { swarm_estimator_trial(state, "joint"); }
void BM_SwarmEstimatorStar(benchmark::State& state) { swarm_estimator_trial(state, "star"); }
BENCHMARK(BM_SwarmEstimatorJoint)->Arg(2)->Arg(3)->Arg(5)->Arg(8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SwarmEstimatorStar)->Arg(2)->Arg(3)->Arg(5)->Arg(8)->Unit(benchmark::kMillisecond);

// One warm-started NMPC control step (shift, roll-out, one Ceres iteration) at horizon N.
void BM_NmpcStep(benchmark::State& state) {
  obsloc::NmpcParams p = config().nmpc;
  p.horizon = static_cast<int>(state.range(0));
  obsloc::NmpcController nmpc(p, config().trial.dt);
  obsloc::ControllerStatus status;
  obsloc::ControllerInput in;
  in.estimate = obsloc::State(2.0, 1.0, 0.5);
  in.covariance = obsloc::Covariance::Identity() * 1e-3;
  for (auto _ : state) {
    benchmark::DoNotOptimize(nmpc.command(in, status));
    ++in.step;
  }
}
BENCHMARK(BM_NmpcStep)->Arg(25)->Arg(50)->Arg(100)->Arg(200)->Unit(benchmark::kMicrosecond);

// One swarm NMPC control step (swarm_nmpc.hpp: warm start, one Ceres iteration over all M
// robots) in a 40-s closed loop on the swarm simulator's truth (trial seed 1's start, the
// controller seeing the true relative states), one iteration a step. Arg: M robots. Counters
// over the loop's steps: the median and p99 of one command() (ms), and the mean time of
// Ceres' parts of a solve (ms).
void swarm_nmpc_loop(benchmark::State& state, const obsloc::NmpcParams& params) {
  const auto& c = config();
  const int M = static_cast<int>(state.range(0));
  const obsloc::RangeSchedule schedule(obsloc::ranging_pairs(M, "all"), c.sim.range_period_steps);
  obsloc::SwarmSimulator sim(c.sim, M, schedule, params.d_safe, 1);
  obsloc::SwarmNmpcController nmpc(params, M, c.trial.dt);
  obsloc::ControllerStatus status;
  obsloc::SwarmControllerInput in;
  std::vector<double> ms;
  double preprocessor = 0.0, residual = 0.0, jacobian = 0.0, linear = 0.0;
  for (auto _ : state) {
    in.estimates.clear();
    in.covariances.clear();
    for (int f = 1; f < M; ++f) {
      in.estimates.push_back(sim.relative_truth(f));
      in.covariances.push_back(obsloc::Covariance::Identity() * 1e-3);
    }
    const auto start = std::chrono::steady_clock::now();
    const std::vector<obsloc::BodyVelocity> u = nmpc.command(in, status);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    const obsloc::NmpcSolveReport& report = nmpc.last_report();
    preprocessor += report.preprocessor_ms;
    residual += report.residual_ms;
    jacobian += report.jacobian_ms;
    linear += report.linear_solver_ms;
    benchmark::DoNotOptimize(sim.step(u));
    ++in.step;
  }
  const double steps = static_cast<double>(ms.size());
  state.counters["preprocessor_ms"] = preprocessor / steps;
  state.counters["residual_ms"] = residual / steps;
  state.counters["jacobian_ms"] = jacobian / steps;
  state.counters["linear_solver_ms"] = linear / steps;
  std::sort(ms.begin(), ms.end());
  auto quantile = [&](double q) { return ms[static_cast<std::size_t>(q * static_cast<double>(ms.size() - 1))]; };
  state.counters["median_ms"] = quantile(0.5);
  state.counters["p99_ms"] = quantile(0.99);
}
void BM_SwarmNmpc(benchmark::State& state) { swarm_nmpc_loop(state, config().nmpc); }
BENCHMARK(BM_SwarmNmpc)->Arg(3)->Arg(5)->Arg(8)->Iterations(4000)->Unit(benchmark::kMillisecond);

// The same with J_O over every pair (nmpc.swarm_observability_pairs: all). Args: M robots,
// the form (0: sum, 1: soft_min with the default p).
void BM_SwarmNmpcAllPairs(benchmark::State& state) {
  obsloc::NmpcParams params = config().nmpc;
  params.swarm_observability_pairs = "all";
  params.swarm_observability_form = state.range(1) == 0 ? "sum" : "soft_min";
  swarm_nmpc_loop(state, params);
}
BENCHMARK(BM_SwarmNmpcAllPairs)
    ->ArgsProduct({{3, 5, 8}, {0, 1}})
    ->ArgNames({"M", "soft_min"})
    ->Iterations(4000)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
