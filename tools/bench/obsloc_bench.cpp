// obsloc_bench: the NMPC's closed-loop solve times on one core, for several horizons (the
// pair) or swarm sizes (--robots: the swarm NMPC); the per-step cost gap of the
// iteration-capped solve to the converged optimum; the same OCP solved by CasADi + IPOPT on
// the same states (the pair at N = 50, the swarm at M = 5); and, optionally, localization
// with capped versus converged solves on the same seeds.
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/sim/metrics.hpp"
#include "obsloc/control/nmpc.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/swarm_controller_runner.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/control/swarm_nmpc.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/io/swarm_records.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace {

using obsloc::Config;
using obsloc::percentile;

struct HorizonResult {
  int horizon = 0;
  int robots = 2;
  std::vector<double> solve_ms, iterations, gap, gap_observability;
  std::vector<obsloc::State> x0;  // saturated initial states, for the CasADi replay
  double trial_wall_s = 0.0;
  double breakdown[4] = {0, 0, 0, 0};  // preprocessor, residual, jacobian, linear solver (ms)
};

// One closed loop (simulator -> estimator -> RTI NMPC) with a converged solve from the same
// warm start every `gap_every` steps.
HorizonResult closed_loop(Config cfg, int horizon, std::uint64_t seed, int steps, int gap_every,
                          int converged_iterations) {
  cfg.nmpc.horizon = horizon;
  HorizonResult out;
  out.horizon = horizon;
  obsloc::Simulator sim(cfg.sim, seed);
  auto estimator = obsloc::make_estimator(cfg.estimator, cfg.ekf);
  obsloc::NmpcController rti(cfg.nmpc, cfg.trial.dt);
  obsloc::NmpcParams conv_params = cfg.nmpc;
  conv_params.max_iterations = converged_iterations;
  obsloc::NmpcController converged(conv_params, cfg.trial.dt);
  obsloc::ControllerStatus status;
  const auto start = std::chrono::steady_clock::now();
  double conv_time = 0.0;
  for (int k = 0; k < steps; ++k) {
    obsloc::ControllerInput in;
    in.step = k;
    in.t = k * cfg.trial.dt;
    in.estimate = estimator->state();
    in.covariance = estimator->covariance();
    const bool measure_gap = gap_every > 0 && k > 0 && k % gap_every == 0;
    std::vector<Eigen::Vector3d> xs;
    std::vector<Eigen::Vector4d> us;
    if (measure_gap) {
      xs = rti.planned_states();
      us = rti.planned_inputs();
    }
    const obsloc::Input u = rti.command(in, status);
    const auto& r = rti.last_report();
    out.solve_ms.push_back(r.solve_ms);
    out.iterations.push_back(r.iterations);
    out.breakdown[0] += r.preprocessor_ms;
    out.breakdown[1] += r.residual_ms;
    out.breakdown[2] += r.jacobian_ms;
    out.breakdown[3] += r.linear_solver_ms;
    out.x0.push_back(rti.planned_states().front());
    if (measure_gap) {
      const auto t0 = std::chrono::steady_clock::now();
      converged.set_plan(xs, us, k - 1);
      const auto best = converged.solve_at(in, /*shift=*/true);
      conv_time += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (best.ok && best.cost > 0.0) out.gap.push_back(status.cost / best.cost - 1.0);
      // J_O alone: the capped plan's dynamics gaps (8b penalty) are in J, not in J_O.
      const double jo_best = converged.plan_observability_cost();
      if (best.ok && jo_best > 0.0) {
        out.gap_observability.push_back(status.cost_observability / jo_best - 1.0);
      }
    }
    const obsloc::Measurements m = sim.step(u);
    estimator->predict(m.velocities, cfg.trial.dt);
    if (m.has_range) estimator->update(obsloc::range_measurement(m.range, m.height_j - m.height_i, cfg.ekf));
  }
  out.trial_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() - conv_time;
  for (double& b : out.breakdown) b /= steps;
  return out;
}

// A swarm plan: follower f's states at index f - 1, the swarm's inputs.
struct SwarmPlan {
  std::vector<std::vector<Eigen::Vector3d>> x;
  std::vector<Eigen::VectorXd> u;
};

SwarmPlan plan_of(const obsloc::SwarmNmpcController& c) {
  SwarmPlan p;
  for (int f = 1; f < c.robots(); ++f) p.x.push_back(c.planned_states(f));
  p.u = c.planned_inputs();
  return p;
}

// A replayed state of the swarm's closed loop for CasADi: every follower's x_0 (8c), and J_O
// of obsloc's capped plan and of the converged plan from the same warm start (that plan too,
// for the script's check that it computes the same J_O).
struct SwarmReplayState {
  std::vector<Eigen::Vector3d> x0;
  double jo_capped = 0.0, jo_converged = 0.0;
  SwarmPlan converged;
};

struct SwarmResult {
  HorizonResult loop;
  std::vector<SwarmReplayState> replay;
};

// One closed loop of `obsloc sim --robots M --controller nmpc` (the swarm simulator on the
// configured ranging pairs, the configured swarm estimator, the swarm NMPC at robot 0 through
// the app's SwarmControllerRunner on SWARM_ESTIMATE's values), with a converged solve from
// the same warm start every `gap_every` steps (and every `replay_every` steps, for CasADi).
SwarmResult swarm_closed_loop(const Config& cfg, std::uint64_t seed, int steps, int gap_every,
                              int converged_iterations, int replay_every) {
  const int M = cfg.sim.robots;
  const double dt = cfg.trial.dt;
  SwarmResult out;
  out.loop.horizon = cfg.nmpc.horizon;
  out.loop.robots = M;
  obsloc::SwarmControllerRunner runner("nmpc", cfg, M, seed);
  const obsloc::SwarmNmpcController& rti = *runner.nmpc();
  obsloc::NmpcParams conv_params = cfg.nmpc;
  conv_params.max_iterations = converged_iterations;
  obsloc::SwarmNmpcController converged(conv_params, M, dt);
  const obsloc::Task task(cfg.task);  // as the runner gives it
  const obsloc::RangeSchedule schedule(obsloc::ranging_pairs(M, cfg.sim.range_pairs), cfg.sim.range_period_steps);
  obsloc::SwarmSimulator sim(cfg.sim, M, schedule, cfg.nmpc.d_safe, seed);
  const auto estimator = obsloc::make_swarm_estimator(cfg.estimator.swarm, M, cfg.estimator, cfg.ekf);
  const auto start = std::chrono::steady_clock::now();
  double conv_time = 0.0;
  for (int k = 0; k < steps; ++k) {
    const obsloc::SwarmEstimateRecord estimate = obsloc::swarm_estimate_record(obsloc::step_utime(k, dt), *estimator);
    const bool measure_gap = gap_every > 0 && k > 0 && k % gap_every == 0;
    const bool replay = replay_every > 0 && k > 0 && k % replay_every == 0;
    SwarmPlan before;
    if (measure_gap || replay) before = plan_of(rti);
    const std::vector<obsloc::BodyVelocity>& u = runner.command(estimate, k, static_cast<double>(k) * dt);
    const obsloc::ControllerStatus& status = runner.status();
    const obsloc::NmpcSolveReport& r = rti.last_report();
    out.loop.solve_ms.push_back(r.solve_ms);
    out.loop.iterations.push_back(r.iterations);
    out.loop.breakdown[0] += r.preprocessor_ms;
    out.loop.breakdown[1] += r.residual_ms;
    out.loop.breakdown[2] += r.jacobian_ms;
    out.loop.breakdown[3] += r.linear_solver_ms;
    if (measure_gap || replay) {
      const auto t0 = std::chrono::steady_clock::now();
      obsloc::SwarmControllerInput in;
      in.step = k;
      in.t = static_cast<double>(k) * dt;
      in.task = task.active() ? &task : nullptr;
      for (const obsloc::FollowerEstimate& f : estimate.followers) {
        in.estimates.push_back(f.x);
        in.covariances.push_back(f.P);
      }
      converged.set_plan(before.x, before.u, k - 1);
      const obsloc::NmpcSolveReport best = converged.solve_at(in, /*shift=*/true);
      // J_O reads each follower's pair view of the inputs, which solve_at leaves as before
      // the solve (command() refreshes them): handing the solved plan back refreshes them.
      SwarmPlan solved = plan_of(converged);
      converged.set_plan(solved.x, solved.u, k);
      const double jo_best = converged.plan_observability_cost();
      conv_time += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (measure_gap && best.ok && best.cost > 0.0) out.loop.gap.push_back(status.cost / best.cost - 1.0);
      if (measure_gap && best.ok && jo_best > 0.0) {
        out.loop.gap_observability.push_back(status.cost_observability / jo_best - 1.0);
      }
      if (replay && best.ok) {
        SwarmReplayState s;
        for (int f = 1; f < M; ++f) s.x0.push_back(rti.planned_states(f).front());
        s.jo_capped = status.cost_observability;
        s.jo_converged = jo_best;
        s.converged = std::move(solved);
        out.replay.push_back(std::move(s));
      }
    }
    const obsloc::SwarmMeasurements m = sim.step(u);
    estimator->predict(m.velocities, dt);
    if (m.range_pair) estimator->update(*m.range_pair, m.range, m.heights);
  }
  out.loop.trial_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() - conv_time;
  for (double& b : out.loop.breakdown) b /= steps;
  return out;
}

// CasADi + IPOPT on the swarm OCP (tools/bench/casadi_swarm_ocp.py) at the replayed states.
nlohmann::json run_casadi_swarm(const std::string& python, const std::string& script,
                                const SwarmResult& s, const Config& cfg, int every, int cpu) {
  nlohmann::json problem;
  problem["robots"] = s.loop.robots;
  problem["horizon"] = cfg.nmpc.horizon;
  problem["dt"] = cfg.nmpc.dt;
  problem["a_O"] = cfg.nmpc.a_O;
  problem["eps_O"] = cfg.nmpc.eps_O;
  problem["w_O"] = cfg.nmpc.w_O;
  problem["distance_power"] = cfg.nmpc.observability_distance_power;
  problem["v_min"] = cfg.nmpc.v_min;
  problem["v_max"] = cfg.nmpc.v_max;
  problem["p_min"] = cfg.nmpc.p_min;
  problem["p_max"] = cfg.nmpc.p_max;
  problem["d_safe"] = cfg.nmpc.d_safe;
  // The stages the plan moves between two replayed states.
  problem["shift_stages"] = static_cast<int>(std::floor(every * cfg.trial.dt / cfg.nmpc.dt + 1e-9));
  auto vec = [](const auto& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
  problem["states"] = nlohmann::json::array();
  for (const SwarmReplayState& r : s.replay) {
    nlohmann::json j;
    for (const auto& x : r.x0) j["x0"].push_back(vec(x));
    j["jo_capped"] = r.jo_capped;
    j["jo_converged"] = r.jo_converged;
    for (const auto& xf : r.converged.x) {
      nlohmann::json states = nlohmann::json::array();
      for (const auto& x : xf) states.push_back(vec(x));
      j["converged_plan"]["x"].push_back(states);
    }
    for (const auto& u : r.converged.u) j["converged_plan"]["u"].push_back(vec(u));
    problem["states"].push_back(j);
  }
  const std::string in = "/tmp/obsloc_bench_swarm_problem.json";
  const std::string out = "/tmp/obsloc_bench_swarm_casadi.json";
  std::ofstream(in) << problem.dump() << "\n";
  const std::string cmd = fmt::format("taskset -c {} {} {} --problem {} --out {}", cpu, python, script, in, out);
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "obsloc_bench: the CasADi run failed: %s\n", cmd.c_str());
    return nullptr;
  }
  std::ifstream result(out);
  return nlohmann::json::parse(result);
}

nlohmann::json run_casadi(const std::string& python, const std::string& script,
                          const HorizonResult& h, const Config& cfg, int every, int cpu) {
  const std::string states = "/tmp/obsloc_bench_states.csv";
  {
    std::ofstream f(states);
    for (std::size_t k = 0; k < h.x0.size(); k += static_cast<std::size_t>(every)) {
      f << fmt::format("{},{},{}\n", h.x0[k][0], h.x0[k][1], h.x0[k][2]);
    }
  }
  const std::string out = "/tmp/obsloc_bench_casadi.json";
  const std::string cmd = fmt::format(
      "taskset -c {} {} {} --states {} --horizon {} --dt {} --a-O {} --eps-O {} --w-O {} "
      "--v-max {} --p-max {} --d-safe {} --out {}",
      cpu, python, script, states, h.horizon, cfg.nmpc.dt, cfg.nmpc.a_O, cfg.nmpc.eps_O, cfg.nmpc.w_O,
      cfg.nmpc.v_max, cfg.nmpc.p_max, cfg.nmpc.d_safe, out);
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "obsloc_bench: the CasADi run failed: %s\n", cmd.c_str());
    return nullptr;
  }
  std::ifstream in(out);
  return nlohmann::json::parse(in);
}

// A row of the solve-time table (first column N or M) and its JSON object.
void print_row(int first, const HorizonResult& h) {
  const double it = std::accumulate(h.iterations.begin(), h.iterations.end(), 0.0) / h.iterations.size();
  std::printf("| %3d | %15.3f | %6.3f | %6.3f | %6.2f | %15.2f | %10.3g (%8.3g) | %9.3g (%8.3g) | %12.2f | %.3f/%.3f/%.3f/%.3f |\n", first,
              percentile(h.solve_ms, 0.5), percentile(h.solve_ms, 0.9), percentile(h.solve_ms, 0.99),
              percentile(h.solve_ms, 1.0), it, percentile(h.gap, 0.5), percentile(h.gap, 0.9),
              percentile(h.gap_observability, 0.5), percentile(h.gap_observability, 0.9),
              h.trial_wall_s, h.breakdown[0], h.breakdown[1], h.breakdown[2], h.breakdown[3]);
  std::fflush(stdout);
}

nlohmann::ordered_json row_json(const HorizonResult& h) {
  nlohmann::ordered_json j;
  j["robots"] = h.robots;
  j["horizon"] = h.horizon;
  j["solve_ms"] = {{"median", percentile(h.solve_ms, 0.5)}, {"p90", percentile(h.solve_ms, 0.9)},
                   {"p99", percentile(h.solve_ms, 0.99)}, {"max", percentile(h.solve_ms, 1.0)}};
  j["iterations_per_step"] = std::accumulate(h.iterations.begin(), h.iterations.end(), 0.0) / h.iterations.size();
  j["cost_gap"] = {{"median", percentile(h.gap, 0.5)}, {"p90", percentile(h.gap, 0.9)}};
  j["observability_cost_gap"] = {{"median", percentile(h.gap_observability, 0.5)},
                                 {"p90", percentile(h.gap_observability, 0.9)},
                                 {"samples", h.gap_observability.size()}};
  j["trial_wall_s"] = h.trial_wall_s;
  j["breakdown_ms_per_step"] = {{"preprocessor", h.breakdown[0]}, {"residual", h.breakdown[1]},
                                {"jacobian", h.breakdown[2]}, {"linear_solver", h.breakdown[3]}};
  return j;
}

// "2,3,5" -> {2, 3, 5}, each in [lo, hi]; the option's name and the bad item on error.
std::vector<int> parse_list(const std::string& text, const char* option, int lo, int hi) {
  std::vector<int> out;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, ',');) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != part.size() || v < lo || v > hi) {
      throw std::invalid_argument(fmt::format("{} '{}': '{}' is not an integer in [{}, {}]", option, text, part, lo, hi));
    }
    out.push_back(v);
  }
  if (out.empty()) throw std::invalid_argument(fmt::format("{} '{}': empty", option, text));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"obsloc_bench: NMPC solve times, cost gap, CasADi comparison"};
  std::string horizons_text = "25,50,100,200";
  std::string robots_text;
  std::uint64_t seed = 3;
  double duration = 40.0;
  int gap_every = 20;
  int converged_iterations = 100;
  bool casadi = false;
  int casadi_every = 10;
  int localization_seeds = 0;
  double localization_duration = 20.0;
  std::string json_out;
  std::string python = OBSLOC_BENCH_PYTHON;
  std::string script = OBSLOC_BENCH_CASADI_SCRIPT;
  std::string swarm_script = OBSLOC_BENCH_CASADI_SWARM_SCRIPT;
  app.add_option("--horizons", horizons_text, "comma-separated N (the pair)")->capture_default_str();
  app.add_option("--robots", robots_text,
                 "comma-separated M in 2..8 instead of --horizons: one closed loop each at the "
                 "configured N (M = 2 the pair's NMPC, M > 2 the swarm NMPC)");
  app.add_option("--seed", seed, "trial seed")->capture_default_str();
  app.add_option("--duration", duration, "closed-loop length, s")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--gap-every", gap_every, "a converged solve every this many steps (0: none)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--converged-iterations", converged_iterations, "iteration cap of the converged solve")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_flag("--casadi", casadi,
               "also solve the OCP with CasADi + IPOPT on the same states (the pair at N = 50; "
               "with --robots the swarm at M = 5)");
  app.add_option("--casadi-every", casadi_every, "replay every this many states")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--localization-seeds", localization_seeds,
                 "compare localization with 1 iteration vs converged solves on this many seeds");
  app.add_option("--localization-duration", localization_duration, "s")->capture_default_str();
  app.add_option("--json", json_out, "write the figures as JSON here");
  std::string config_path;
  app.add_option("--config", config_path, "a config file over the embedded default (obsloc config --check)");
  app.add_option("--python", python, "the venv's python for CasADi")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  // One core, as the targets are stated: the first of those it may run on (taskset -c C
  // keeps it on C), the CasADi script on the same one (the bench waits for it).
  cpu_set_t set;
  CPU_ZERO(&set);
  int cpu = 0;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    while (cpu < CPU_SETSIZE - 1 && !CPU_ISSET(cpu, &set)) ++cpu;
  }
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  sched_setaffinity(0, sizeof(set), &set);

  const std::optional<std::string> config_file =
      config_path.empty() ? std::nullopt : std::optional<std::string>(config_path);
  obsloc::LoadedConfig loaded;
  std::vector<int> horizons, robots;
  try {
    loaded = obsloc::load_config(config_file);
    if (robots_text.empty()) {
      horizons = parse_list(horizons_text, "--horizons", 1, 100000);
    } else {
      robots = parse_list(robots_text, "--robots", 2, obsloc::kMaxRobots);
    }
  } catch (const obsloc::ConfigError& e) {
    std::fprintf(stderr, "obsloc_bench: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "obsloc_bench: %s\n", e.what());
    return 2;
  }
  const Config& cfg = loaded.config;
  const int steps = static_cast<int>(duration / cfg.trial.dt);

  nlohmann::ordered_json report;
  report["obsloc_version"] = obsloc::obsloc_version();
  report["seed"] = seed;
  report["duration_s"] = duration;
  report["cpu"] = cpu;
  std::printf("obsloc_bench: seed %llu, %.0f s closed loop, core %d, %d iteration(s) a step\n\n",
              static_cast<unsigned long long>(seed), duration, cpu, cfg.nmpc.max_iterations);
  std::printf("| %s | solve median ms | p90 ms | p99 ms | max ms | iterations/step | cost gap median (p90) | J_O gap median (p90) | trial wall s | pre/res/jac/lin ms |\n",
              robots.empty() ? "  N" : "  M");
  std::printf("|----:|----------------:|-------:|-------:|-------:|----------------:|----------------------:|---------------------:|-------------:|:-------------------|\n");
  HorizonResult n50;
  for (int n : horizons) {
    HorizonResult h = closed_loop(cfg, n, seed, steps, gap_every, converged_iterations);
    print_row(n, h);
    report["horizons"].push_back(row_json(h));
    if (n == 50) n50 = std::move(h);
  }
  SwarmResult m5;
  for (int m : robots) {
    if (m == 2) {  // the pair: what `obsloc sim` runs at sim.robots 2
      const obsloc::LoadedConfig pair = obsloc::load_config(config_file, {{"sim.robots", "2", "--robots"}});
      const HorizonResult h = closed_loop(pair.config, pair.config.nmpc.horizon, seed, steps, gap_every,
                                          converged_iterations);
      print_row(m, h);
      report["robots"].push_back(row_json(h));
      continue;
    }
    obsloc::LoadedConfig swarm;
    try {
      swarm = obsloc::load_config(config_file, {{"sim.robots", std::to_string(m), "--robots"}});
    } catch (const obsloc::ConfigError& e) {
      std::fprintf(stderr, "obsloc_bench: %s\n", e.what());
      return 2;
    }
    const bool replay = casadi && m == 5;
    SwarmResult s = swarm_closed_loop(swarm.config, seed, steps, gap_every, converged_iterations,
                                      replay ? casadi_every : 0);
    print_row(m, s.loop);
    report["robots"].push_back(row_json(s.loop));
    if (replay) m5 = std::move(s);
  }

  if (casadi && robots.empty() && n50.horizon == 50) {
    const nlohmann::json c = run_casadi(python, script, n50, cfg, casadi_every, cpu);
    if (!c.is_null()) {
      std::vector<double> ours;
      for (std::size_t k = 0; k < n50.solve_ms.size(); k += static_cast<std::size_t>(casadi_every)) {
        ours.push_back(n50.solve_ms[k]);
      }
      const double om = percentile(ours, 0.5), cm = c["solve_ms"]["median"].get<double>();
      std::printf("\nSame OCP (N = 50), %zu states of the closed loop: CasADi + IPOPT (warm-started) "
                  "median %.3f ms, p90 %.3f ms, max %.2f ms; obsloc median %.3f ms on the same "
                  "states: CasADi/obsloc = %.1fx\n",
                  ours.size(), cm, c["solve_ms"]["p90"].get<double>(), c["solve_ms"]["max"].get<double>(),
                  om, cm / om);
      report["casadi"] = c;
      report["casadi_over_obsloc_median"] = cm / om;
    }
  } else if (casadi && !robots.empty()) {
    if (m5.replay.empty()) {
      std::fprintf(stderr, "obsloc_bench: --casadi with --robots needs M = 5 in the list and a "
                           "converged solve at a replayed step\n");
      return 2;
    }
    const obsloc::Config c5 = obsloc::load_config(config_file, {{"sim.robots", "5", "--robots"}}).config;
    const nlohmann::json c = run_casadi_swarm(python, swarm_script, m5, c5, casadi_every, cpu);
    if (c.is_null()) return 1;
    std::vector<double> ours;
    for (std::size_t k = static_cast<std::size_t>(casadi_every); k < m5.loop.solve_ms.size();
         k += static_cast<std::size_t>(casadi_every)) {
      ours.push_back(m5.loop.solve_ms[k]);
    }
    const double om = percentile(ours, 0.5);
    auto q = [&](const char* key, const char* stat) {
      return c[key].is_null() ? std::nan("") : c[key][stat].get<double>();
    };
    std::printf("\nSame swarm OCP (M = 5, N = %d; 8b-8f as constraints, 8d at d_safe), %d states of the "
                "closed loop every %d steps, IPOPT warm-started, %d failed:\n",
                c5.nmpc.horizon, c["states"].get<int>(), casadi_every, c["failures"].get<int>());
    std::printf("| solver | solve median ms | p90 ms | max ms | J_O median | J_O / obsloc capped median (p90) | J_O / obsloc converged median (p90) |\n");
    std::printf("|:--|--:|--:|--:|--:|--:|--:|\n");
    std::printf("| CasADi + IPOPT (opti.solve) | %.1f | %.1f | %.1f | %.3g | %.3g (%.3g) | %.3g (%.3g) |\n",
                q("solve_ms", "median"), q("solve_ms", "p90"), q("solve_ms", "max"),
                q("observability_cost", "median"), q("over_capped", "median"), q("over_capped", "p90"),
                q("over_converged", "median"), q("over_converged", "p90"));
    std::printf("| IPOPT's own wall time | %.1f | %.1f | %.1f | | | |\n", q("ipopt_ms", "median"),
                q("ipopt_ms", "p90"), q("ipopt_ms", "max"));
    std::printf("| obsloc, %d iteration(s) (these states) | %.3f | %.3f | %.3f | | | |\n",
                c5.nmpc.max_iterations, om, percentile(ours, 0.9), percentile(ours, 1.0));
    std::printf("IPOPT iterations median %.0f; CasADi/obsloc median solve = %.0fx; the script's J_O of "
                "obsloc's converged plans within %.2g (relative) of obsloc's\n",
                q("iterations", "median"), q("solve_ms", "median") / om,
                c["j_o_check_max_relative_difference"].is_null()
                    ? std::nan("")
                    : c["j_o_check_max_relative_difference"].get<double>());
    if (c.contains("closest_pair_m") && !c["closest_pair_m"]["ipopt"].is_null() &&
        !c["closest_pair_m"]["obsloc_converged"].is_null()) {
      std::printf("Closest two robots in the plan (median over the states): IPOPT %.3f m, obsloc "
                  "converged %.3f m (obsloc plans 8d on radii widened by the estimates' uncertainty)\n",
                  c["closest_pair_m"]["ipopt"]["median"].get<double>(),
                  c["closest_pair_m"]["obsloc_converged"]["median"].get<double>());
    }
    report["casadi_swarm"] = c;
    report["casadi_swarm"]["obsloc_solve_ms"] = {
        {"median", om}, {"p90", percentile(ours, 0.9)}, {"max", percentile(ours, 1.0)}};
  }

  if (localization_seeds > 0) {
    std::printf("\nLocalization, %d seeds x %.0f s: 1 iteration a step vs converged solves (cap %d)\n",
                localization_seeds, localization_duration, converged_iterations);
    std::printf("| iterations cap | converged trials | t_conv max-axis mean s | t_conv max s | pos RMSE last 5 s (pooled) m | solve median ms |\n");
    std::printf("|---:|---:|---:|---:|---:|---:|\n");
    for (int cap : {1, converged_iterations}) {
      std::vector<obsloc::ConfigOverride> ov{
          {"nmpc.max_iterations", std::to_string(cap), "bench"},
          {"trial.duration", fmt::format("{}", localization_duration), "bench"}};
      const obsloc::LoadedConfig lc = obsloc::load_config(config_file, ov);
      int conv = 0;
      std::vector<double> tmax, med;
      double sq = 0.0;
      for (int s = 1; s <= localization_seeds; ++s) {
        obsloc::TrialSpec spec;
        spec.controller = "nmpc";
        spec.seed = static_cast<std::uint64_t>(s);
        const obsloc::TrialResult r = obsloc::run_trial(lc, spec);
        conv += r.metrics.converged_all() ? 1 : 0;
        double worst = 0.0;
        for (const auto& a : r.metrics.axis) worst = std::max(worst, a.t_conv.value_or(localization_duration));
        tmax.push_back(worst);
        sq += std::pow(r.metrics.axis[0].rmse_last, 2) + std::pow(r.metrics.axis[1].rmse_last, 2);
        med.push_back(r.solve_ms ? r.solve_ms->median : 0.0);
      }
      std::printf("| %d | %d/%d | %.2f | %.2f | %.3f | %.3f |\n", cap, conv, localization_seeds,
                  std::accumulate(tmax.begin(), tmax.end(), 0.0) / tmax.size(),
                  *std::max_element(tmax.begin(), tmax.end()), std::sqrt(sq / localization_seeds),
                  percentile(med, 0.5));
      std::fflush(stdout);
    }
  }
  if (!json_out.empty()) std::ofstream(json_out) << report.dump(2) << "\n";
  return 0;
}
