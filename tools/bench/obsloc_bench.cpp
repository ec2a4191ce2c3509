// obsloc_bench: the NMPC's closed-loop solve times on one core, for several horizons; the
// per-step cost gap of the iteration-capped solve to the converged optimum; the same OCP
// solved by CasADi + IPOPT on the same states; and, optionally, localization with capped
// versus converged solves on the same seeds.
#include <sched.h>

#include <algorithm>
#include <chrono>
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
#include "obsloc/app/trial.hpp"

namespace {

using obsloc::Config;
using obsloc::percentile;

struct HorizonResult {
  int horizon = 0;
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

nlohmann::json run_casadi(const std::string& python, const std::string& script,
                          const HorizonResult& h, const Config& cfg, int every) {
  const std::string states = "/tmp/obsloc_bench_states.csv";
  {
    std::ofstream f(states);
    for (std::size_t k = 0; k < h.x0.size(); k += static_cast<std::size_t>(every)) {
      f << fmt::format("{},{},{}\n", h.x0[k][0], h.x0[k][1], h.x0[k][2]);
    }
  }
  const std::string out = "/tmp/obsloc_bench_casadi.json";
  const std::string cmd = fmt::format(
      "taskset -c 0 {} {} --states {} --horizon {} --dt {} --a-O {} --eps-O {} --w-O {} "
      "--v-max {} --p-max {} --d-safe {} --out {}",
      python, script, states, h.horizon, cfg.nmpc.dt, cfg.nmpc.a_O, cfg.nmpc.eps_O, cfg.nmpc.w_O,
      cfg.nmpc.v_max, cfg.nmpc.p_max, cfg.nmpc.d_safe, out);
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "obsloc_bench: the CasADi run failed: %s\n", cmd.c_str());
    return nullptr;
  }
  std::ifstream in(out);
  return nlohmann::json::parse(in);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"obsloc_bench: NMPC solve times, cost gap, CasADi comparison"};
  std::string horizons_text = "25,50,100,200";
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
  app.add_option("--horizons", horizons_text, "comma-separated N")->capture_default_str();
  app.add_option("--seed", seed, "trial seed")->capture_default_str();
  app.add_option("--duration", duration, "closed-loop length, s")->capture_default_str();
  app.add_option("--gap-every", gap_every, "a converged solve every this many steps (0: none)")
      ->capture_default_str();
  app.add_option("--converged-iterations", converged_iterations, "iteration cap of the converged solve")
      ->capture_default_str();
  app.add_flag("--casadi", casadi, "also solve the N = 50 OCP with CasADi + IPOPT on the same states");
  app.add_option("--casadi-every", casadi_every, "replay every this many states")->capture_default_str();
  app.add_option("--localization-seeds", localization_seeds,
                 "compare localization with 1 iteration vs converged solves on this many seeds");
  app.add_option("--localization-duration", localization_duration, "s")->capture_default_str();
  app.add_option("--json", json_out, "write the figures as JSON here");
  std::string config_path;
  app.add_option("--config", config_path, "a config file over the embedded default (obsloc config --check)");
  app.add_option("--python", python, "the venv's python for CasADi")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  // One core, as the targets are stated.
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(0, &set);
  sched_setaffinity(0, sizeof(set), &set);

  const std::optional<std::string> config_file =
      config_path.empty() ? std::nullopt : std::optional<std::string>(config_path);
  obsloc::LoadedConfig loaded;
  try {
    loaded = obsloc::load_config(config_file);
  } catch (const obsloc::ConfigError& e) {
    std::fprintf(stderr, "obsloc_bench: %s\n", e.what());
    return 2;
  }
  const Config& cfg = loaded.config;
  const int steps = static_cast<int>(duration / cfg.trial.dt);
  std::vector<int> horizons;
  std::stringstream ss(horizons_text);
  for (std::string part; std::getline(ss, part, ',');) horizons.push_back(std::stoi(part));

  nlohmann::ordered_json report;
  report["obsloc_version"] = obsloc::obsloc_version();
  report["seed"] = seed;
  report["duration_s"] = duration;
  std::printf("obsloc_bench: seed %llu, %.0f s closed loop, one core, %d iteration(s) a step\n\n",
              static_cast<unsigned long long>(seed), duration, cfg.nmpc.max_iterations);
  std::printf("|   N | solve median ms | p90 ms | p99 ms | max ms | iterations/step | cost gap median (p90) | J_O gap median (p90) | trial wall s | pre/res/jac/lin ms |\n");
  std::printf("|----:|----------------:|-------:|-------:|-------:|----------------:|----------------------:|---------------------:|-------------:|:-------------------|\n");
  HorizonResult n50;
  for (int n : horizons) {
    HorizonResult h = closed_loop(cfg, n, seed, steps, gap_every, converged_iterations);
    const double it = std::accumulate(h.iterations.begin(), h.iterations.end(), 0.0) / h.iterations.size();
    std::printf("| %3d | %15.3f | %6.3f | %6.3f | %6.2f | %15.2f | %10.3g (%8.3g) | %9.3g (%8.3g) | %12.2f | %.3f/%.3f/%.3f/%.3f |\n", n,
                percentile(h.solve_ms, 0.5), percentile(h.solve_ms, 0.9), percentile(h.solve_ms, 0.99),
                percentile(h.solve_ms, 1.0), it, percentile(h.gap, 0.5), percentile(h.gap, 0.9),
                percentile(h.gap_observability, 0.5), percentile(h.gap_observability, 0.9),
                h.trial_wall_s, h.breakdown[0], h.breakdown[1], h.breakdown[2], h.breakdown[3]);
    std::fflush(stdout);
    nlohmann::ordered_json j;
    j["horizon"] = n;
    j["solve_ms"] = {{"median", percentile(h.solve_ms, 0.5)}, {"p90", percentile(h.solve_ms, 0.9)},
                     {"p99", percentile(h.solve_ms, 0.99)}, {"max", percentile(h.solve_ms, 1.0)}};
    j["iterations_per_step"] = it;
    j["cost_gap"] = {{"median", percentile(h.gap, 0.5)}, {"p90", percentile(h.gap, 0.9)}};
    j["observability_cost_gap"] = {{"median", percentile(h.gap_observability, 0.5)},
                                   {"p90", percentile(h.gap_observability, 0.9)}};
    j["trial_wall_s"] = h.trial_wall_s;
    report["horizons"].push_back(j);
    if (n == 50) n50 = std::move(h);
  }

  if (casadi && n50.horizon == 50) {
    const nlohmann::json c = run_casadi(python, script, n50, cfg, casadi_every);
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
