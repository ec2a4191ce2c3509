// `obsloc node sim|estimator|controller`: one live node per process.
#include <optional>

#include "live_commands.hpp"
#include "live_util.hpp"
#include "obsloc/app/live_nodes.hpp"
#include "obsloc/app/swarm_live_nodes.hpp"

namespace obsloc::tools {
namespace {

std::optional<double> positive_or_none(const std::optional<double>& d) {
  if (d && *d > 0.0) return d;
  return std::nullopt;
}

void print_drop_summary(const std::string& node, const ChannelCounts& c) {
  long malformed = 0, invalid = 0, stale = 0;
  for (const auto& [k, v] : c.malformed) malformed += v;
  for (const auto& [k, v] : c.invalid) invalid += v;
  for (const auto& [k, v] : c.stale) stale += v;
  log_line(fmt::format("obsloc node {}: dropped {} messages (malformed {}, invalid {}, stale {})",
                       node, c.dropped(), malformed, invalid, stale));
}

// Runs `node` until it finishes or a stop is requested, then prints its summary lines.
template <class Node>
void run_sim_node(Node& node) {
  node.run(stop_requested);
  const auto report = node.report();
  log_line(fmt::format("obsloc node sim: {} steps, {:.2f} s simulated in {:.2f} s wall ({:.2f}x)",
                       node.steps_done(), report["sim_time_s"].template get<double>(),
                       report["wall_s"].template get<double>(), report["speed_achieved"].template get<double>()));
  print_drop_summary("sim", node.counts());
  print_json_line(report);
}

template <class Node>
void run_estimator_node(Node& node) {
  node.run(stop_requested);
  const auto report = node.report();
  log_line(fmt::format("obsloc node estimator: {} estimates, {} without a range",
                       report["estimates"].template get<long>(),
                       report["estimates_without_range"].template get<long>()));
  print_drop_summary("estimator", node.counts());
  print_json_line(report);
}

template <class Node>
void run_controller_node(Node& node, const std::string& controller) {
  node.run(stop_requested);
  const auto report = node.report();
  log_line(fmt::format("obsloc node controller ({}): {} estimates answered, {} superseded, {} "
                       "failsafe commands",
                       controller, report["answered"].template get<long>(),
                       report["superseded"].template get<long>(),
                       report["failsafe_commands"].template get<long>()));
  print_drop_summary("controller", node.counts());
  print_json_line(report);
}

}  // namespace

int run_node_sim(const SimCmdOptions& o) {
  install_stop_handlers();
  const LoadedConfig cfg = load_node_config(o.common);
  SimNodeOptions opt;
  opt.seed = o.common.seed;
  opt.duration = o.common.duration ? positive_or_none(o.common.duration)
                                   : std::optional<double>(cfg.config.trial.duration);
  opt.speed = o.speed;
  opt.lockstep = o.lockstep;
  opt.lockstep_timeout_s = o.lockstep_timeout;
  opt.meta_controller = o.meta_controller;
  opt.relative_yaw = o.relative_yaw;
  if (cfg.config.sim.robots > 2 && o.relative_yaw) {
    log_line("obsloc: --relative-yaw is the pair's example; sim.robots > 2 is a swarm");
    return 2;
  }
  LcmBus bus(o.common.lcm_url);
  if (cfg.config.sim.robots > 2) {
    SwarmSimNode node(bus, cfg, opt);
    run_sim_node(node);
  } else {
    SimNode node(bus, cfg, opt);
    run_sim_node(node);
  }
  return 0;
}

int run_node_estimator(const EstimatorCmdOptions& o) {
  install_stop_handlers();
  const LoadedConfig cfg = load_node_config(o.common);
  EstimatorNodeOptions opt;
  opt.range_wait_s = o.range_wait_ms / 1000.0;
  opt.odometry_wait_s = o.odometry_wait_ms / 1000.0;
  opt.range_stale_s = o.range_stale;
  opt.duration = positive_or_none(o.common.duration);
  opt.log = log_line;
  LcmBus bus(o.common.lcm_url);
  if (cfg.config.sim.robots > 2) {
    SwarmEstimatorNode node(bus, cfg.config, opt);
    run_estimator_node(node);
  } else {
    EstimatorNode node(bus, cfg.config, opt);
    run_estimator_node(node);
  }
  return 0;
}

int run_node_controller(const ControllerCmdOptions& o) {
  install_stop_handlers();
  const LoadedConfig cfg = load_node_config(o.common);
  ControllerNodeOptions opt;
  opt.controller = o.controller;
  opt.seed = o.common.seed;
  opt.estimate_timeout_s = o.estimate_timeout;
  opt.failsafe_period_s = o.failsafe_period;
  opt.duration = positive_or_none(o.common.duration);
  opt.log = log_line;
  LcmBus bus(o.common.lcm_url);
  if (cfg.config.sim.robots > 2) {
    SwarmControllerNode node(bus, cfg, opt);
    run_controller_node(node, o.controller);
  } else {
    ControllerNode node(bus, cfg, opt);
    run_controller_node(node, o.controller);
  }
  return 0;
}

}  // namespace obsloc::tools
