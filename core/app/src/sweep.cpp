// The sweep's run: DIR's lock and definition, the campaigns opened, one trial pool over all of
// them, each campaign's summary when it is complete, sweep.csv; the dry run's calibration.
#include "obsloc/app/sweep.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "obsloc/app/directory_lock.hpp"
#include "obsloc/app/parallel_tasks.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/app/sweep_table.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/io/json_file.hpp"

namespace obsloc {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

constexpr const char* kDefinitionFile = "sweep.json";

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Removes the DIR/cells/<cell>/seed-<S> directories that the plan does not have (--force),
// and the same under DIR/slurm/shards (a Slurm sweep's shards of each campaign).
void remove_stale_campaigns(const fs::path& dir, const SweepPlan& plan) {
  std::set<std::string> names, seeds;
  for (const auto& c : plan.cells) names.insert(c.name);
  for (const auto s : plan.definition.seeds) seeds.insert(fmt::format("seed-{}", s));
  for (const fs::path& cells : {dir / "cells", dir / "slurm" / "shards"}) {
    if (!fs::exists(cells)) continue;
    for (const auto& cell : fs::directory_iterator(cells)) {
      if (names.count(cell.path().filename().string()) == 0) {
        fs::remove_all(cell.path());
        continue;
      }
      if (!cell.is_directory()) continue;
      for (const auto& seed : fs::directory_iterator(cell.path())) {
        if (seeds.count(seed.path().filename().string()) == 0) fs::remove_all(seed.path());
      }
    }
  }
}

// Every open campaign holds its lock file open: raises the soft limit of open files to what
// the sweep needs (the campaigns, each running trial's log, some spare) up to the hard limit.
void ensure_file_descriptors(std::size_t campaigns, int jobs) {
  const rlim_t needed = static_cast<rlim_t>(campaigns) + static_cast<rlim_t>(std::max(jobs, 64)) + 64;
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) != 0 || lim.rlim_cur == RLIM_INFINITY || lim.rlim_cur >= needed) return;
  if (lim.rlim_max != RLIM_INFINITY && lim.rlim_max < needed) {
    throw std::runtime_error(fmt::format(
        "a sweep of {} campaigns holds {} files open, but this process may open {} at most "
        "(ulimit -Hn): fewer cells or seeds per run",
        campaigns, needed, static_cast<unsigned long long>(lim.rlim_max)));
  }
  lim.rlim_cur = needed;
  ::setrlimit(RLIMIT_NOFILE, &lim);
}

}  // namespace

void prepare_sweep_directory(const std::string& dir_name, const SweepPlan& plan, bool force) {
  const fs::path dir(dir_name);
  const ojson here = definition_json(plan);
  const fs::path path = dir / kDefinitionFile;
  if (fs::exists(path)) {
    const std::string diff = definition_difference(read_json_file(path.string()), here);
    if (!diff.empty()) {
      if (!force) {
        throw std::runtime_error(fmt::format(
            "{}: this directory holds a sweep of another definition ({}); use another --out, or "
            "--force to discard what the new definition does not share",
            dir_name, diff));
      }
      remove_stale_campaigns(dir, plan);
    }
  } else if (!force) {
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().filename() == kSweepLockFile) continue;
      throw std::runtime_error(fmt::format(
          "{}: not empty and not a sweep directory (no {}; it holds {}); use another --out, or "
          "--force to sweep into it",
          dir_name, kDefinitionFile, e.path().filename().string()));
    }
  }
  write_file_atomically(path.string(), here.dump(2) + "\n");
}

SweepPlan read_sweep_plan(const std::string& dir) {
  const fs::path path = fs::path(dir) / kDefinitionFile;
  if (!fs::exists(path)) throw std::runtime_error(fmt::format("{}: not a sweep directory (no {})", dir, kDefinitionFile));
  const ojson j = read_json_file(path.string());
  try {
    return plan_sweep(definition_from_json(j, path.string()));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(fmt::format("{}: {}", path.string(), e.what()));
  }
}

SweepOutcome run_sweep(const SweepPlan& plan, const SweepRun& run,
                       const std::function<void(const CampaignProgress&)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir(run.out_dir);
  fs::create_directories(dir);
  const DirectoryLock lock(dir.string(), kSweepLockFile);  // before anything is written into DIR
  prepare_sweep_directory(run.out_dir, plan, run.force);
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  ensure_file_descriptors(static_cast<std::size_t>(plan.campaigns()),
                          run.jobs > 0 ? run.jobs : static_cast<int>(hw));

  const auto& d = plan.definition;
  std::vector<std::unique_ptr<OpenCampaign>> campaigns;
  struct Task {
    std::size_t campaign;
    std::size_t trial;  // into its pending()
  };
  std::vector<Task> tasks;
  int skipped = 0;
  for (std::size_t cell = 0; cell < plan.cells.size(); ++cell) {
    for (const std::uint64_t seed : d.seeds) {
      CampaignSpec spec;
      spec.out_dir = plan.campaign_dir(run.out_dir, cell, seed);
      spec.controllers = d.controllers;
      spec.trials = d.trials;
      spec.seed = seed;
      spec.force = run.force;
      campaigns.push_back(std::make_unique<OpenCampaign>(plan.configs[cell], spec));
      const OpenCampaign& c = *campaigns.back();
      skipped += c.skipped();
      for (std::size_t i = 0; i < c.pending().size(); ++i) tasks.push_back({campaigns.size() - 1, i});
      if (c.pending().empty()) write_campaign_summary(c.dir(), seconds_since(start));
    }
  }

  std::vector<std::atomic<std::size_t>> remaining(campaigns.size());
  for (std::size_t i = 0; i < campaigns.size(); ++i) remaining[i] = campaigns[i]->pending().size();
  std::mutex mutex;
  CampaignProgress state;
  state.total = static_cast<int>(tasks.size());
  state.skipped = skipped;
  run_tasks_in_parallel(run.jobs, tasks.size(), [&](std::size_t t) {
    const OpenCampaign& c = *campaigns[tasks[t].campaign];
    c.run(tasks[t].trial);
    if (--remaining[tasks[t].campaign] == 0) write_campaign_summary(c.dir(), seconds_since(start));
    const std::lock_guard<std::mutex> guard(mutex);
    ++state.done;
    state.elapsed_s = seconds_since(start);
    state.last = fmt::format("{} {}",
                             fs::relative(c.dir(), dir / "cells").string(), c.trial_label(tasks[t].trial));
    if (progress) progress(state);
  });
  write_sweep_table(run.out_dir, plan);

  SweepOutcome outcome;
  outcome.wall_s = seconds_since(start);
  outcome.ran = static_cast<int>(tasks.size());
  outcome.skipped = skipped;
  outcome.campaigns = static_cast<int>(campaigns.size());
  return outcome;
}

SweepCalibration calibrate_sweep(const SweepPlan& plan) {
  const auto start = std::chrono::steady_clock::now();
  const auto& d = plan.definition;
  SweepCalibration out;
  for (std::size_t cell = 0; cell < plan.cells.size(); ++cell) {
    out.trial_s.emplace_back();
    for (const auto& controller : d.controllers) {
      TrialSpec t;
      t.controller = controller;
      t.seed = trial_seed(d.seeds.front(), 0);
      t.trial_index = 0;
      const auto t0 = std::chrono::steady_clock::now();
      if (plan.configs[cell].config.sim.robots > 2) {
        (void)run_swarm_trial(plan.configs[cell], t);
      } else {
        (void)run_trial(plan.configs[cell], t);
      }
      const double s = seconds_since(t0);
      out.trial_s.back().push_back(s);
      out.core_hours += s * static_cast<double>(d.seeds.size()) * d.trials / 3600.0;
    }
  }
  out.calibration_s = seconds_since(start);
  return out;
}

}  // namespace obsloc
