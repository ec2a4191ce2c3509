// The live and replay subcommands of `obsloc` (docs/live.md, docs/flight-csv.md):
//   node sim | node estimator | node controller   one LCM node per process
//   live                                          all three (+ lcm-logger) as child processes
//   replay FILE                                   the estimator over a recorded flight
//   export-csv LOG                                a sim log as a flight CSV
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "swarm_options.hpp"

namespace obsloc::tools {

inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

// Options every node and `live` share.
struct CommonNodeOptions {
  std::string lcm_url = kDefaultLcmUrl;
  std::optional<std::string> config;
  std::string scenario;
  std::uint64_t seed = 1;
  std::optional<double> duration;  // s of simulated time
  SwarmOptions swarm;              // --robots M > 2: the swarm's nodes
};

struct SimCmdOptions {
  CommonNodeOptions common;
  double speed = 1.0;
  bool lockstep = false;
  double lockstep_timeout = 1.0;
  std::string meta_controller;
  std::optional<double> relative_yaw;
};

struct EstimatorCmdOptions {
  CommonNodeOptions common;
  double range_wait_ms = 2.0;
  double odometry_wait_ms = 20.0;
  double range_stale = 0.5;
};

struct ControllerCmdOptions {
  CommonNodeOptions common;
  std::string controller = "random";
  double estimate_timeout = 0.5;
  double failsafe_period = 0.1;
};

struct LiveCmdOptions {
  CommonNodeOptions common;
  std::string controller = "random";
  double speed = 1.0;
  bool lockstep = false;
  std::string log;
  std::string logger;  // lcm-logger executable
  double estimate_timeout = 0.5;
  double range_wait_ms = 2.0;
  std::optional<double> relative_yaw;
};

struct ReplayCmdOptions {
  std::string file;
  std::string out;
  std::string whatif;
  std::optional<std::string> config;
  bool skip_invalid = false;
  std::uint64_t seed = 1;
  std::string columns;  // a column map (YAML) for a CSV from another logger; empty: none
};

struct ExportCmdOptions {
  std::string log;
  std::string out;
};

class LiveCommands {
 public:
  explicit LiveCommands(CLI::App& app);
  // The exit code if one of these subcommands was given on the command line.
  std::optional<int> run();

 private:
  CLI::App* node_ = nullptr;
  CLI::App* node_sim_ = nullptr;
  CLI::App* node_estimator_ = nullptr;
  CLI::App* node_controller_ = nullptr;
  CLI::App* live_ = nullptr;
  CLI::App* replay_ = nullptr;
  CLI::App* export_ = nullptr;
  SimCmdOptions sim_;
  EstimatorCmdOptions estimator_;
  ControllerCmdOptions controller_;
  LiveCmdOptions live_opts_;
  ReplayCmdOptions replay_opts_;
  ExportCmdOptions export_opts_;
};

// Registers the subcommands on `app`; keep the result alive until after parsing.
std::unique_ptr<LiveCommands> add_live_commands(CLI::App& app);

// Implementations (tools/nodes.cpp, tools/live.cpp, tools/replay.cpp).
int run_node_sim(const SimCmdOptions& o);
int run_node_estimator(const EstimatorCmdOptions& o);
int run_node_controller(const ControllerCmdOptions& o);
int run_live(const LiveCmdOptions& o);
int run_replay(const ReplayCmdOptions& o);
int run_export_csv(const ExportCmdOptions& o);

}  // namespace obsloc::tools
