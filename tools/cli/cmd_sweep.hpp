// The `obsloc sweep` subcommand: options, the dry run's estimate, progress output; on Slurm
// the submission, the status, and the two modes the batch scripts call (a task, the merge).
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
  // --status DIR
  std::string status;
  // --slurm and its options
  bool slurm = false;
  std::string partition, time;
  int max_running = 0;
  std::vector<std::string> sbatch_args;
  int shards = 1;
  int cpus_per_task = 1;
  // What the batch scripts run: --slurm-task I, --slurm-merge
  std::optional<int> slurm_task;
  bool slurm_merge = false;
};

void add_sweep_options(CLI::App& cmd, SweepOptions& o);
int run_sweep(const SweepOptions& o);

}  // namespace obsloc::tools
