// Registration of the live and replay subcommands.
#include "live_commands.hpp"

#include "cli_checks.hpp"

namespace obsloc::tools {
namespace {

void add_common(CLI::App& cmd, CommonNodeOptions& o, bool with_seed, bool with_scenario) {
  cmd.add_option("--lcm", o.lcm_url, "LCM URL (UDP multicast: keep ttl=0)")->capture_default_str();
  cmd.add_option("--config", o.config, "YAML file overriding any subset of the default")
      ->check(CLI::ExistingFile);
  if (with_scenario) {
    cmd.add_option("--scenario", o.scenario, "localize or formation (overrides task.scenario)")
        ->check(CLI::IsMember({"localize", "formation"}));
  }
  if (with_seed) cmd.add_option("--seed", o.seed, "trial seed")->capture_default_str();
  add_swarm_options(cmd, o.swarm);
}

}  // namespace

LiveCommands::LiveCommands(CLI::App& app) {
  node_ = app.add_subcommand("node", "run one live node (simulator, estimator or controller) on LCM");
  node_->require_subcommand(1);

  node_sim_ = node_->add_subcommand("sim", "the simulator: flies the latest VELOCITY_COMMAND, "
                                           "publishes odometry, ranges and ground truth");
  add_common(*node_sim_, sim_.common, true, true);
  node_sim_->add_option("--duration", sim_.common.duration,
                        "simulated seconds to run (default trial.duration; 0: until stopped)")
      ->check(Finite)
      ->check(NonNegative);
  node_sim_->add_option("--speed", sim_.speed, "simulated seconds per wall-clock second")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();
  node_sim_->add_flag("--lockstep", sim_.lockstep,
                      "wait for the command answering each step before flying it");
  node_sim_->add_option("--lockstep-timeout", sim_.lockstep_timeout,
                        "wall seconds to wait for that command")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();
  node_sim_->add_option("--meta-controller", sim_.meta_controller,
                        "controller name to record in TRIAL_META");
  node_sim_->add_option("--relative-yaw", sim_.relative_yaw,
                        "paper example: yaw_i = 0 and yaw_j = this (rad)")
      ->check(Finite);

  node_estimator_ = node_->add_subcommand(
      "estimator", "the estimator: ODOMETRY_I/J and RANGE in, RELATIVE_ESTIMATE out");
  add_common(*node_estimator_, estimator_.common, false, false);
  node_estimator_->add_option("--duration", estimator_.common.duration,
                              "stop after the estimate at this simulated time (s)")
      ->check(Finite)
      ->check(NonNegative);
  node_estimator_->add_option("--range-wait-ms", estimator_.range_wait_ms,
                              "wall ms to wait for a step's range after its odometry")
      ->check(Finite)
      ->check(NonNegative)
      ->capture_default_str();
  node_estimator_->add_option("--odometry-wait-ms", estimator_.odometry_wait_ms,
                              "wall ms to wait for the other robot's odometry")
      ->check(Finite)
      ->check(NonNegative)
      ->capture_default_str();
  node_estimator_->add_option("--range-stale", estimator_.range_stale,
                              "simulated seconds without a range reported as an outage")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();

  node_controller_ = node_->add_subcommand(
      "controller", "the controller: RELATIVE_ESTIMATE in, VELOCITY_COMMAND and CONTROLLER_STATUS out");
  add_common(*node_controller_, controller_.common, true, true);
  node_controller_->add_option("--controller", controller_.controller, "random or nmpc")
      ->check(CLI::IsMember({"random", "nmpc"}))
      ->capture_default_str();
  node_controller_->add_option("--duration", controller_.common.duration,
                               "stop at the first estimate at or after this simulated time (s)")
      ->check(Finite)
      ->check(NonNegative);
  node_controller_->add_option("--estimate-timeout", controller_.estimate_timeout,
                               "wall seconds without an estimate before commanding zero velocity")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();
  node_controller_->add_option("--failsafe-period", controller_.failsafe_period,
                               "wall seconds between zero commands while no estimate comes")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();

  live_ = app.add_subcommand("live", "simulator, estimator and controller as separate processes on LCM");
  add_common(*live_, live_opts_.common, true, true);
  live_->add_option("--duration", live_opts_.common.duration,
                    "simulated seconds (default trial.duration; 0: until SIGINT/SIGTERM)")
      ->check(Finite)
      ->check(NonNegative);
  live_->add_option("--speed", live_opts_.speed, "simulated seconds per wall-clock second")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();
  live_->add_option("--controller", live_opts_.controller, "random or nmpc")
      ->check(CLI::IsMember({"random", "nmpc"}))
      ->capture_default_str();
  live_->add_option("--log", live_opts_.log, "record every channel into this LCM log (lcm-logger)");
  live_->add_option("--logger", live_opts_.logger,
                    "lcm-logger executable (default: $OBSLOC_LCM_LOGGER, else the project venv's)");
  live_->add_flag("--lockstep", live_opts_.lockstep,
                  "the simulator waits for each step's command (reproduces `obsloc sim`)");
  live_->add_option("--estimate-timeout", live_opts_.estimate_timeout,
                    "controller: wall seconds without an estimate before commanding zero")
      ->check(Finite)
      ->check(Positive)
      ->capture_default_str();
  live_->add_option("--range-wait-ms", live_opts_.range_wait_ms,
                    "estimator: wall ms to wait for a step's range after its odometry")
      ->check(Finite)
      ->check(NonNegative)
      ->capture_default_str();
  live_->add_option("--relative-yaw", live_opts_.relative_yaw,
                    "paper example: yaw_i = 0 and yaw_j = this (rad)")
      ->check(Finite);

  replay_ = app.add_subcommand("replay", "run the estimator over a recorded flight (LCM log or CSV)");
  replay_->add_option("file", replay_opts_.file, "LCM log or flight CSV (docs/flight-csv.md)")
      ->required()
      ->check(CLI::ExistingFile);
  replay_->add_option("--out", replay_opts_.out,
                      "output directory (default: replay-<file name> in the current directory)");
  replay_->add_option("--controller-what-if", replay_opts_.whatif,
                      "also log what this controller would have commanded (WHATIF_VELOCITY_COMMAND)")
      ->check(CLI::IsMember({"nmpc", "random"}));
  replay_->add_option("--config", replay_opts_.config,
                      "YAML configuration (default: the log's TRIAL_META, else the default)")
      ->check(CLI::ExistingFile);
  replay_->add_flag("--skip-invalid", replay_opts_.skip_invalid,
                    "CSV: count and skip invalid values and rows instead of stopping");
  replay_->add_option("--columns", replay_opts_.columns,
                      "column map (YAML) of a two-robot CSV from another logger: names, units, "
                      "delimiter (docs/flight-csv.md)")
      ->check(CLI::ExistingFile);
  replay_->add_option("--seed", replay_opts_.seed,
                      "what-if random controller's seed when the log has no TRIAL_META")
      ->capture_default_str();

  export_ = app.add_subcommand("export-csv", "write an LCM log's odometry, ranges and truth as a flight CSV");
  export_->add_option("log", export_opts_.log, "LCM log")->required()->check(CLI::ExistingFile);
  export_->add_option("--out", export_opts_.out, "CSV file (default: standard output)");
}

std::optional<int> LiveCommands::run() {
  if (node_->parsed()) {
    if (node_sim_->parsed()) return run_node_sim(sim_);
    if (node_estimator_->parsed()) return run_node_estimator(estimator_);
    if (node_controller_->parsed()) return run_node_controller(controller_);
  }
  if (live_->parsed()) return run_live(live_opts_);
  if (replay_->parsed()) return run_replay(replay_opts_);
  if (export_->parsed()) return run_export_csv(export_opts_);
  return std::nullopt;
}

std::unique_ptr<LiveCommands> add_live_commands(CLI::App& app) {
  return std::make_unique<LiveCommands>(app);
}

}  // namespace obsloc::tools
