// `obsloc sweep`: the definition from the options, checked whole, then the dry run, the run or
// the Slurm submission; the status; a Slurm array task and the merge job.
#include "cmd_sweep.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "cmd_campaign.hpp"
#include "self_exe.hpp"
#include "obsloc/app/sweep.hpp"
#include "obsloc/app/sweep_slurm.hpp"
#include "obsloc/app/sweep_status.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc::tools {

void add_sweep_options(CLI::App& cmd, SweepOptions& o) {
  cmd.add_option("--out", o.out, "sweep directory");
  cmd.add_option("--set", o.sets,
                 "KEY=V1,V2,...: a config key and its values; the cells are the product of all "
                 "--set (repeat it)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd.add_option("--config", o.config, "base YAML file overriding any subset of the default")
      ->check(CLI::ExistingFile);
  cmd.add_option("--seeds", o.seeds, "campaign seeds: 1-20, 1,3,5 or both (1-5,8)");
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
  cmd.add_option("--status", o.status,
                 "DIR: the sweep's campaigns and, on Slurm, every array task: finished, running, "
                 "queued, failed (from the files and squeue/sacct); writes nothing");

  auto* slurm = cmd.add_flag("--slurm", o.slurm,
                             "submit to Slurm instead of running here: one job array over cell x "
                             "seed x shard, then a dependent merge job; rerun to resubmit what is missing");
  const std::string group = "Slurm (with --slurm)";
  cmd.add_option("--partition", o.partition, "sbatch --partition")->needs(slurm)->group(group);
  cmd.add_option("--time", o.time, "sbatch --time of each array task (e.g. 2:00:00)")->needs(slurm)->group(group);
  cmd.add_option("--max-running", o.max_running, "array tasks running at once (the array's %K)")
      ->check(CLI::Range(1, 100000))
      ->needs(slurm)
      ->group(group);
  cmd.add_option("--sbatch-arg", o.sbatch_args, "an argument for sbatch as given (repeat it: --sbatch-arg=--qos=low)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->allow_extra_args(false)
      ->needs(slurm)
      ->group(group);
  cmd.add_option("--shards", o.shards, "array tasks per campaign (each runs every N-th trial)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str()
      ->needs(slurm)
      ->group(group);
  cmd.add_option("--cpus-per-task", o.cpus_per_task, "sbatch --cpus-per-task, the threads of each task")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str()
      ->needs(slurm)
      ->group(group);
  // What the batch scripts call: hidden (an empty group).
  cmd.add_option("--slurm-task", o.slurm_task, "run array task I of the Slurm sweep in --out")->group("");
  cmd.add_flag("--slurm-merge", o.slurm_merge, "merge the Slurm sweep in --out")->group("");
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
  if (o.slurm) {
    // A task: every N-th trial of one campaign (the first shards take one more when N does
    // not divide the trials), all controllers, on --cpus-per-task threads.
    const int per_task = (d.trials + o.shards - 1) / o.shards;
    double lo = 1e300, hi = 0.0;
    for (std::size_t i = 0; i < plan.cells.size(); ++i) {
      double t = 0.0;
      for (const double s : cal.trial_s[i]) t += s * per_task;
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
    const std::string span = hi - lo < 0.05 * hi ? fmt::format("{:.3g}", hi) : fmt::format("{:.3g}-{:.3g}", lo, hi);
    std::cout << fmt::format(
        "slurm: {} array tasks ({} cells x {} seeds x {} shards) of up to {} trials per controller, about "
        "{} s of one core each (divide by --cpus-per-task {}; set --time with a margin)\n",
        static_cast<std::size_t>(plan.campaigns()) * static_cast<std::size_t>(o.shards), plan.cells.size(),
        d.seeds.size(), o.shards, per_task, span, o.cpus_per_task);
  }
  return 0;
}

// A line per campaign under way and per task running or failed; the rest counted, queued and
// unsubmitted tasks as ranges (a sweep may have thousands).
void print_status(const SweepStatus& st) {
  int merged = 0, untouched = 0, unmerged = 0;
  for (const auto& c : st.campaigns) {
    merged += c.merged;
    untouched += c.finished == 0;
    unmerged += !c.merged && c.finished == c.trials;
  }
  std::cout << fmt::format("sweep {}: {} of {} trials finished; {} of {} campaigns complete (summary written); "
                           "sweep.csv {}\n",
                           st.dir, st.trials_finished, st.trials, merged, st.campaigns.size(),
                           st.sweep_csv ? "written" : "not written");
  for (const auto& c : st.campaigns) {
    if (c.finished > 0 && c.finished < c.trials) {
      std::cout << fmt::format("  {}/seed-{}: {}/{}\n", c.cell, c.seed, c.finished, c.trials);
    }
  }
  if (unmerged > 0) std::cout << fmt::format("  {} campaigns with every trial done, not merged yet\n", unmerged);
  if (untouched > 0) std::cout << fmt::format("  {} campaigns not started\n", untouched);
  if (!st.slurm) return;
  std::map<std::string, int> counts;
  std::map<std::string, std::vector<int>> waiting;  // "queued (Resources)", "not submitted": tasks
  for (const auto& t : st.tasks) {
    ++counts[t.state];
    if (t.state == "queued" || t.state == "not submitted") {
      waiting[t.state + (t.detail.empty() ? "" : " (" + t.detail + ")")].push_back(t.task);
    }
  }
  std::string summary;
  for (const auto& [state, n] : counts) summary += fmt::format("{}{} {}", summary.empty() ? "" : ", ", n, state);
  std::cout << fmt::format("slurm: {} array tasks ({} a campaign): {}; accounting {}\n", st.tasks.size(),
                           st.shards, summary, st.accounting ? "on (sacct)" : "off (states from the files and squeue)");
  for (const auto& t : st.tasks) {
    if (t.state == "finished" || t.state == "queued" || t.state == "not submitted") continue;
    std::cout << fmt::format("  task {}: {} ({}/{} trials) {}{}{}\n", t.task, t.state, t.finished, t.trials,
                             t.campaign, t.detail.empty() ? "" : ": ", t.detail);
  }
  for (const auto& [what, tasks] : waiting) std::cout << fmt::format("  {}: tasks {}\n", what, array_ranges(tasks));
  std::cout << fmt::format("merge job {}: {}\n", st.merge_job.empty() ? "-" : st.merge_job, st.merge_state);
}

int submit(const SweepPlan& plan, const SweepOptions& o) {
  SlurmSweepOptions s;
  s.shards = o.shards;
  s.cpus_per_task = o.cpus_per_task;
  s.partition = o.partition;
  s.time = o.time;
  s.max_running = o.max_running;
  s.sbatch_args = o.sbatch_args;
  s.obsloc = self_exe();
  s.force = o.force;
  const SlurmSubmission sub = submit_slurm_sweep(plan, o.out, s);
  const auto tasks = slurm_sweep_tasks(plan, o.shards);
  std::cout << fmt::format("sweep on Slurm: {} array tasks ({} cells x {} seeds x {} shards): {} finished, {} still "
                           "queued or running, {} submitted now\n",
                           tasks.size(), plan.cells.size(), plan.definition.seeds.size(), o.shards, sub.finished,
                           sub.active.size(), sub.submitted.size());
  if (!sub.array_job.empty()) {
    std::cout << fmt::format("  array job {}: tasks {}{}\n", sub.array_job, array_ranges(sub.submitted),
                             o.max_running > 0 ? fmt::format(", at most {} at once", o.max_running) : "");
  }
  if (!sub.merge_job.empty()) std::cout << fmt::format("  merge job {} (after the array tasks succeed)\n", sub.merge_job);
  if (sub.array_job.empty() && sub.merge_job.empty()) {
    std::cout << (sub.active.empty() ? "  nothing to submit: every trial is finished and merged\n"
                                     : "  nothing to submit: the rest is queued or running, with its merge job\n");
  }
  std::cout << fmt::format("  obsloc sweep --status {}\n", o.out);
  return 0;
}

}  // namespace

int run_sweep(const SweepOptions& o) {
  if (!o.status.empty()) {
    print_status(sweep_status(o.status));
    return 0;
  }
  if (o.out.empty()) {
    std::cerr << "obsloc: sweep: --out DIR is required (or --status DIR)\n";
    return 2;
  }
  if (o.slurm_task) {
    const auto outcome = run_slurm_sweep_task(o.out, *o.slurm_task, o.jobs, campaign_progress_printer());
    std::cerr << fmt::format("sweep task {}: {} trials run, {} already done, wall time {:.1f} s\n", *o.slurm_task,
                             outcome.ran, outcome.skipped, outcome.wall_s);
    return 0;
  }
  if (o.slurm_merge) {
    merge_slurm_sweep(o.out);
    std::cerr << fmt::format("sweep merge: {}/sweep.csv written\n", o.out);
    return 0;
  }
  if (o.sets.empty() || o.seeds.empty()) {
    std::cerr << "obsloc: sweep: --set KEY=V1,V2,... and --seeds are required\n";
    return 2;
  }
  SweepPlan plan;
  try {
    plan = plan_sweep(definition_from(o));
    if (o.slurm || o.shards != 1) (void)slurm_sweep_tasks(plan, o.shards);  // --shards checked first
  } catch (const std::invalid_argument& e) {
    std::cerr << "obsloc: sweep: " << e.what() << "\n";
    return 2;
  }
  if (o.dry_run) return dry_run(plan, o);
  if (o.slurm) return submit(plan, o);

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
