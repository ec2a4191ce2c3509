// The swarm options of `obsloc sim` and `obsloc campaign`: each overrides its config key.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "obsloc/io/config.hpp"

namespace obsloc::tools {

struct SwarmOptions {
  std::optional<int> robots;    // sim.robots
  std::string range_pairs;      // sim.range_pairs
  std::string estimator;        // estimator.swarm
};

inline void add_swarm_options(CLI::App& cmd, SwarmOptions& o) {
  cmd.add_option("--robots", o.robots, "M robots, 2..8 (overrides sim.robots; > 2: the swarm)")
      ->check(CLI::Range(2, 8));
  cmd.add_option("--range-pairs", o.range_pairs, "all or star (overrides sim.range_pairs)")
      ->check(CLI::IsMember({"all", "star"}));
  cmd.add_option("--swarm-estimator", o.estimator, "joint or star (overrides estimator.swarm)")
      ->check(CLI::IsMember({"joint", "star"}));
}

inline void append_swarm_overrides(const SwarmOptions& o, std::vector<ConfigOverride>& out) {
  if (o.robots) out.push_back({"sim.robots", std::to_string(*o.robots), "--robots"});
  if (!o.range_pairs.empty()) out.push_back({"sim.range_pairs", o.range_pairs, "--range-pairs"});
  if (!o.estimator.empty()) out.push_back({"estimator.swarm", o.estimator, "--swarm-estimator"});
}

}  // namespace obsloc::tools
