// The `obsloc sweep` subcommand: options, the dry run's estimate, progress output.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace obsloc::tools {

struct SweepOptions {
  std::string out;
  std::vector<std::string> sets;
  std::optional<std::string> config;
  std::string seeds;
  int trials = 30;
  std::string controllers = "nmpc,random";
  std::optional<int> robots;
  std::string baseline;
  int jobs = 0;
  bool force = false;
  bool dry_run = false;
};

void add_sweep_options(CLI::App& cmd, SweepOptions& o);
int run_sweep(const SweepOptions& o);

}  // namespace obsloc::tools
