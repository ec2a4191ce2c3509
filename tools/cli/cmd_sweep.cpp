// `obsloc sweep`: the definition from the options, checked whole, then the dry run or the run.
#include "cmd_sweep.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "cmd_campaign.hpp"
#include "obsloc/app/sweep.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc::tools {

void add_sweep_options(CLI::App& cmd, SweepOptions& o) {
  cmd.add_option("--out", o.out, "sweep directory")->required();
  cmd.add_option("--set", o.sets,
                 "KEY=V1,V2,...: a config key and its values; the cells are the product of all "
                 "--set (repeat it)")
      ->required()
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd.add_option("--config", o.config, "base YAML file overriding any subset of the default")
      ->check(CLI::ExistingFile);
  cmd.add_option("--seeds", o.seeds, "campaign seeds: 1-20, 1,3,5 or both (1-5,8)")->required();
  cmd.add_option("--trials", o.trials, "trials per controller and campaign")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd.add_option("--controllers", o.controllers, "comma-separated: nmpc,random")
      ->capture_default_str();
  cmd.add_option("--robots", o.robots, "M robots, 2..8 (overrides sim.robots in every cell)")
      ->check(CLI::Range(2, 8));
  cmd.add_option("--baseline", o.baseline, "the cell the others are compared with (default: the first)");
  cmd.add_option("--jobs", o.jobs, "parallel trials across the sweep (default: number of cores)")
      ->check(CLI::Range(1, 1024));
  cmd.add_flag("--force", o.force,
               "reuse a DIR made by another sweep definition, discarding what it does not share");
  cmd.add_flag("--dry-run", o.dry_run,
               "print the cells, the trials and an estimate of the core-hours; write nothing");
}

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string part;
  while (std::getline(ss, part, sep))
    if (!part.empty()) out.push_back(part);
  return out;
}

SweepDefinition definition_from(const SweepOptions& o) {
  SweepDefinition d;
  for (const auto& s : o.sets) d.sets.push_back(parse_sweep_set(s));
  if (o.config) {
    std::ifstream in(*o.config, std::ios::binary);
    if (!in) throw ConfigError(fmt::format("{}: cannot open the config file", *o.config));
    std::stringstream buffer;
    buffer << in.rdbuf();
    d.base_config = buffer.str();
    d.base_config_source = *o.config;
  }
  d.seeds = parse_seed_list(o.seeds);
  d.trials = o.trials;
  d.controllers = split(o.controllers, ',');
  d.robots = o.robots;
  d.baseline = o.baseline;
  return d;
}

void print_plan(const SweepPlan& plan, const std::string& out) {
  const auto& d = plan.definition;
  std::cout << fmt::format(
      "sweep: {} cells x {} seeds x {} trials x {} controllers = {} trials in {} campaigns -> {}\n",
      plan.cells.size(), d.seeds.size(), d.trials, d.controllers.size(), plan.trials(),
      plan.campaigns(), out);
  for (std::size_t i = 0; i < plan.cells.size(); ++i) {
    std::cout << fmt::format("  cell {}: {}{}\n", i + 1, plan.cells[i].name,
                             plan.cells[i].name == d.baseline ? "  (baseline)" : "");
  }
}

int dry_run(const SweepPlan& plan, const SweepOptions& o) {
  print_plan(plan, o.out);
  const auto& d = plan.definition;
  std::cout << fmt::format("calibration: trial 0 of seed {} per controller and cell, in memory ...\n",
                           d.seeds.front());
  std::cout.flush();
  const SweepCalibration cal = calibrate_sweep(plan);
  for (std::size_t i = 0; i < plan.cells.size(); ++i) {
    std::string times;
    for (std::size_t c = 0; c < d.controllers.size(); ++c) {
      times += fmt::format("{}{} {:.2f} s", c ? ", " : "", d.controllers[c], cal.trial_s[i][c]);
    }
    std::cout << fmt::format("  {}: {} a trial\n", plan.cells[i].name, times);
  }
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const int jobs = o.jobs > 0 ? o.jobs : static_cast<int>(hw);
  std::cout << fmt::format(
      "estimate: {:.3g} core-hours (calibration {:.1f} s; logs not written in it), about {:.3g} h "
      "of wall time at --jobs {} if the machine has {} free cores\n",
      cal.core_hours, cal.calibration_s, cal.core_hours / jobs, jobs, jobs);
  return 0;
}

}  // namespace

int run_sweep(const SweepOptions& o) {
  SweepPlan plan;
  try {
    plan = plan_sweep(definition_from(o));
  } catch (const std::invalid_argument& e) {
    std::cerr << "obsloc: sweep: " << e.what() << "\n";
    return 2;
  }
  if (o.dry_run) return dry_run(plan, o);

  const auto progress = campaign_progress_printer();
  SweepRun run;
  run.out_dir = o.out;
  run.jobs = o.jobs;
  run.force = o.force;
  const SweepOutcome out = obsloc::run_sweep(plan, run, progress);
  std::cerr << fmt::format(
      "sweep: {} trials run, {} already done, {} campaigns, wall time {:.1f} s -> {}/sweep.csv\n",
      out.ran, out.skipped, out.campaigns, out.wall_s, o.out);
  return 0;
}

}  // namespace obsloc::tools
