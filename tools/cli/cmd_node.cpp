// `obsloc node sim|estimator|controller`: one live node per process.
#include <optional>

#include "live_commands.hpp"
#include "live_util.hpp"
#include "obsloc/app/live_nodes.hpp"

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
  LcmBus bus(o.common.lcm_url);
  SimNode node(bus, cfg, opt);
  node.run(stop_requested);
  const auto report = node.report();
  log_line(fmt::format("obsloc node sim: {} steps, {:.2f} s simulated in {:.2f} s wall ({:.2f}x)",
                       node.steps_done(), report["sim_time_s"].get<double>(),
                       report["wall_s"].get<double>(), report["speed_achieved"].get<double>()));
  print_drop_summary("sim", node.counts());
  print_json_line(report);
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
  EstimatorNode node(bus, cfg.config, opt);
  node.run(stop_requested);
  const auto report = node.report();
  log_line(fmt::format("obsloc node estimator: {} estimates, {} without a range",
                       report["estimates"].get<long>(),
                       report["estimates_without_range"].get<long>()));
  print_drop_summary("estimator", node.counts());
  print_json_line(report);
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
  ControllerNode node(bus, cfg, opt);
  node.run(stop_requested);
  const auto report = node.report();
  log_line(fmt::format("obsloc node controller ({}): {} estimates answered, {} superseded, {} "
                       "failsafe commands",
                       o.controller, report["answered"].get<long>(),
                       report["superseded"].get<long>(), report["failsafe_commands"].get<long>()));
  print_drop_summary("controller", node.counts());
  print_json_line(report);
  return 0;
}

}  // namespace obsloc::tools
