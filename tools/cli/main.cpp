// obsloc: the command-line front end (config, sim, campaign, merge, sweep; node, live, replay,
// export-csv in live_commands.cpp).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cmd_campaign.hpp"
#include "cmd_sweep.hpp"
#include "cli_checks.hpp"
#include "live_commands.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/app/trial.hpp"
#include "swarm_options.hpp"

namespace {

// Progress of a long `obsloc sim` on stderr, like the campaign's: nothing in the first 2 s of
// wall time (a 40-s trial never prints), then at most every 2 s: on a terminal one line
// rewritten in place, else a line each time (stdout, --json included, is untouched).
std::function<void(std::int64_t, std::int64_t)> sim_progress(double dt) {
  const bool tty = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  auto last = start;
  bool printed = false;
  return [=](std::int64_t done, std::int64_t steps) mutable {
    const auto now = std::chrono::steady_clock::now();
    const double wall = std::chrono::duration<double>(now - start).count();
    const bool end = done == steps;
    if (end ? !printed : (wall < 2.0 || std::chrono::duration<double>(now - last).count() < 2.0)) return;
    last = now;
    printed = true;
    const double eta = done > 0 ? wall / static_cast<double>(done) * static_cast<double>(steps - done) : 0.0;
    std::fprintf(stderr, "%ssim: %.0f of %.0f s simulated (%.0f %%), %.1f s elapsed, ETA %.0f s%s",
                 tty ? "\r" : "", static_cast<double>(done) * dt, static_cast<double>(steps) * dt,
                 100.0 * static_cast<double>(done) / static_cast<double>(steps), wall, eta,
                 tty && !end ? "   " : "\n");
    std::fflush(stderr);
  };
}

int run_swarm_sim(const obsloc::LoadedConfig& cfg, const obsloc::TrialSpec& spec, bool json) {
  const obsloc::SwarmTrialResult r = obsloc::run_swarm_trial(cfg, spec);
  if (json) {
    std::cout << obsloc::to_json(r).dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("{} seed {}, {} robots, {} estimator ({} pairs): ", r.controller, r.seed,
                           r.robots, r.estimator, r.range_pairs);
  for (const auto& f : r.followers) {
    std::cout << fmt::format("follower {} t_conv {}  ", f.robot,
                             f.t_conv ? fmt::format("{:.2f} s", *f.t_conv) : "never");
  }
  std::cout << fmt::format("pooled rmse x {:.3f} y {:.3f} psi {:.3f}, min_distance {:.3f} m, wall {:.3f} s\n",
                           r.rmse_pooled[0], r.rmse_pooled[1], r.rmse_pooled[2], r.min_distance, r.wall_s);
  return 0;
}

int run_sim(const std::optional<std::string>& config_path, const std::string& scenario,
            const obsloc::tools::SwarmOptions& swarm, obsloc::TrialSpec spec,
            std::optional<double> duration, bool json) {
  std::vector<obsloc::ConfigOverride> overrides;
  if (!scenario.empty()) overrides.push_back({"task.scenario", scenario, "--scenario"});
  if (duration) overrides.push_back({"trial.duration", fmt::format("{}", *duration), "--duration"});
  obsloc::tools::append_swarm_overrides(swarm, overrides);
  const obsloc::LoadedConfig cfg = obsloc::load_config(config_path, overrides);
  spec.progress = sim_progress(cfg.config.trial.dt);
  if (cfg.config.sim.robots > 2) return run_swarm_sim(cfg, spec, json);
  const obsloc::TrialResult r = obsloc::run_trial(cfg, spec);
  if (json) {
    std::cout << obsloc::to_json(r).dump() << "\n";
  } else {
    const char* axes[3] = {"x", "y", "psi"};
    std::cout << fmt::format("{} seed {}: ", r.controller, r.seed);
    for (int a = 0; a < 3; ++a) {
      const auto& m = r.metrics.axis[a];
      std::cout << fmt::format("t_conv_{} {} rmse_{} {:.3f}  ", axes[a],
                               m.t_conv ? fmt::format("{:.2f} s", *m.t_conv) : "never", axes[a],
                               m.rmse_last);
    }
    std::cout << fmt::format("min_distance {:.3f} m, wall {:.3f} s\n", r.min_distance, r.wall_s);
    if (!spec.log_path.empty()) std::cout << "log: " << spec.log_path << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"obsloc: range-based relative localization with observability-maximizing NMPC"};
  app.require_subcommand(1);
  app.set_version_flag("--version", obsloc::obsloc_version());

  auto* config_cmd = app.add_subcommand("config", "print the embedded default configuration");
  std::optional<std::string> config_check;
  config_cmd->add_option("--check", config_check, "validate FILE and print the merged result");

  auto* sim = app.add_subcommand("sim", "run one closed-loop trial");
  obsloc::TrialSpec spec;
  std::optional<std::string> sim_config;
  std::string sim_scenario;
  std::optional<double> sim_duration;
  bool sim_json = false;
  sim->add_option("--controller", spec.controller, "random or nmpc")
      ->check(CLI::IsMember({"random", "nmpc"}))
      ->capture_default_str();
  sim->add_option("--seed", spec.seed, "trial seed")->capture_default_str();
  sim->add_option("--duration", sim_duration, "trial length, s (overrides trial.duration)")
      ->check(obsloc::tools::Finite)
      ->check(obsloc::tools::Positive);
  sim->add_option("--config", sim_config, "YAML file overriding any subset of the default")
      ->check(CLI::ExistingFile);
  sim->add_option("--scenario", sim_scenario, "localize or formation (overrides task.scenario)")
      ->check(CLI::IsMember({"localize", "formation"}));
  sim->add_option("--log", spec.log_path, "write the LCM event log here");
  sim->add_option("--lcm", spec.lcm_url, "also publish live on this LCM URL (udpm://...?ttl=0)");
  sim->add_option("--relative-yaw", spec.relative_yaw,
                  "paper example: yaw_i = 0 and yaw_j = this (rad)")
      ->check(obsloc::tools::Finite);
  sim->add_flag("--json", sim_json, "print one JSON object of the trial's results");
  obsloc::tools::SwarmOptions sim_swarm;
  obsloc::tools::add_swarm_options(*sim, sim_swarm);

  obsloc::tools::CampaignOptions campaign_opts;
  auto* campaign = app.add_subcommand("campaign", "run the paired Monte Carlo comparison");
  obsloc::tools::add_campaign_options(*campaign, campaign_opts);
  obsloc::tools::MergeOptions merge_opts;
  auto* merge = app.add_subcommand("merge", "join shard directories into one campaign");
  obsloc::tools::add_merge_options(*merge, merge_opts);
  obsloc::tools::SweepOptions sweep_opts;
  auto* sweep = app.add_subcommand("sweep", "campaigns of every cell of --set values on every seed");
  obsloc::tools::add_sweep_options(*sweep, sweep_opts);
  const auto live_cmds = obsloc::tools::add_live_commands(app);  // node, live, replay, export-csv

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints the problem; every usage error exits 2 (as config errors), --help 0.
    return app.exit(e) == 0 ? 0 : 2;
  }

  try {
    if (config_cmd->parsed()) {
      if (config_check) {
        std::cout << obsloc::load_config(*config_check).yaml;
      } else {
        std::cout << obsloc::default_config_yaml();
      }
      return 0;
    }
    if (sim->parsed()) return run_sim(sim_config, sim_scenario, sim_swarm, spec, sim_duration, sim_json);
    if (campaign->parsed()) return obsloc::tools::run_campaign(campaign_opts);
    if (merge->parsed()) return obsloc::tools::run_merge(merge_opts);
    if (sweep->parsed()) return obsloc::tools::run_sweep(sweep_opts);
    if (const auto rc = live_cmds->run()) return *rc;
  } catch (const obsloc::ConfigError& e) {
    std::cerr << "obsloc: config error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "obsloc: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
