// The sweep on Slurm: task numbering, what is finished, the batch scripts, the submissions
// and their record, a task's run and the merge.
#include "obsloc/app/sweep_slurm.hpp"

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "obsloc/app/directory_lock.hpp"
#include "obsloc/app/slurm_client.hpp"
#include "obsloc/app/sweep.hpp"
#include "obsloc/app/sweep_table.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/io/json_file.hpp"

namespace obsloc {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

constexpr const char* kRecordFile = "slurm/slurm.json";

std::string shell_quoted(const std::string& s) {
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

int record_shards(const ojson& record, const std::string& sweep_dir) {
  if (!record.is_object() || !record.contains("shards") || !record["shards"].is_number_integer() ||
      record["shards"].get<int>() < 1) {
    throw std::runtime_error(fmt::format("{}/{}: key 'shards' missing or not a positive integer", sweep_dir, kRecordFile));
  }
  return record["shards"].get<int>();
}

// The job ids of every submission: arrays and merge jobs.
std::vector<std::string> recorded_jobs(const ojson& record) {
  std::vector<std::string> jobs;
  if (!record.is_object() || !record.contains("submissions")) return jobs;
  for (const auto& s : record["submissions"]) {
    for (const char* key : {"array_job", "merge_job"}) {
      if (s.contains(key) && s[key].is_string()) jobs.push_back(s[key].get<std::string>());
    }
  }
  return jobs;
}

std::string task_script(const std::string& obsloc, const std::string& dir) {
  return fmt::format(
      "#!/bin/bash\n"
      "# One array task of the obsloc sweep in {0}: one shard of one (cell, seed) campaign\n"
      "# (task I: DIR/slurm/slurm.json and DIR/sweep.json say which). Written by `obsloc sweep --slurm`.\n"
      "exec {1} sweep --out {2} --slurm-task \"$SLURM_ARRAY_TASK_ID\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
      dir, shell_quoted(obsloc), shell_quoted(dir));
}

std::string merge_script(const std::string& obsloc, const std::string& dir) {
  return fmt::format(
      "#!/bin/bash\n"
      "# The obsloc sweep in {0}: merges the shards into the campaign directories, writes sweep.csv.\n"
      "# Written by `obsloc sweep --slurm`.\n"
      "exec {1} sweep --out {2} --slurm-merge\n",
      dir, shell_quoted(obsloc), shell_quoted(dir));
}

void write_script(const fs::path& path, const std::string& text) {
  write_file_atomically(path.string(), text);
  fs::permissions(path, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                            fs::perms::others_read | fs::perms::others_exec);
}

std::vector<std::string> common_sbatch_args(const SlurmSweepOptions& o) {
  std::vector<std::string> a;
  if (!o.partition.empty()) a.push_back("--partition=" + o.partition);
  if (!o.time.empty()) a.push_back("--time=" + o.time);
  a.insert(a.end(), o.sbatch_args.begin(), o.sbatch_args.end());
  return a;
}

// --force: a shard or campaign directory of another set-up (say, another base config) loses
// its trials, as a local sweep's --force does; opening it with force does that.
void discard_other_setups(const SweepPlan& plan, const std::string& dir, const SlurmSweepTask& task,
                          const CampaignSpec& shard) {
  CampaignSpec s = shard;
  s.force = true;
  { const OpenCampaign open(plan.configs[task.cell], s); }
  if (task.shard != 1) return;
  s.out_dir = plan.campaign_dir(dir, task.cell, task.seed);
  s.shard_index = 1;
  s.shard_count = 1;
  const OpenCampaign campaign(plan.configs[task.cell], s);
}

}  // namespace

std::vector<SlurmSweepTask> slurm_sweep_tasks(const SweepPlan& plan, int shards) {
  if (shards < 1) throw std::invalid_argument(fmt::format("--shards {}: must be at least 1", shards));
  if (shards > plan.definition.trials) {
    throw std::invalid_argument(fmt::format("--shards {}: more shards than the {} trials of a campaign", shards,
                                            plan.definition.trials));
  }
  std::vector<SlurmSweepTask> tasks;
  for (std::size_t cell = 0; cell < plan.cells.size(); ++cell) {
    for (const std::uint64_t seed : plan.definition.seeds) {
      for (int k = 1; k <= shards; ++k) tasks.push_back({cell, seed, k});
    }
  }
  return tasks;
}

CampaignSpec slurm_task_spec(const SweepPlan& plan, const std::string& sweep_dir,
                             const SlurmSweepTask& task, int shards) {
  CampaignSpec spec;
  spec.out_dir = fmt::format("{}/slurm/shards/{}/seed-{}/shard-{}-of-{}", sweep_dir, plan.cells.at(task.cell).name,
                             task.seed, task.shard, shards);
  spec.controllers = plan.definition.controllers;
  spec.trials = plan.definition.trials;
  spec.seed = task.seed;
  spec.shard_index = task.shard;
  spec.shard_count = shards;
  return spec;
}

int slurm_task_trials_finished(const SweepPlan& plan, const std::string& sweep_dir,
                               const SlurmSweepTask& task, int shards) {
  const CampaignSpec spec = slurm_task_spec(plan, sweep_dir, task, shards);
  const std::string campaign = plan.campaign_dir(sweep_dir, task.cell, task.seed);
  int n = 0;
  for (const auto& t : shard_trials(spec)) n += trial_finished(spec.out_dir, t) || trial_finished(campaign, t);
  return n;
}

ojson read_slurm_record(const std::string& sweep_dir) {
  const fs::path path = fs::path(sweep_dir) / kRecordFile;
  if (!fs::exists(path)) return ojson();
  return read_json_file(path.string());
}

std::string array_ranges(const std::vector<int>& tasks) {
  std::vector<int> t(tasks);
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  std::string out;
  for (std::size_t i = 0; i < t.size();) {
    std::size_t j = i;
    while (j + 1 < t.size() && t[j + 1] == t[j] + 1) ++j;
    out += (out.empty() ? "" : ",") + (j == i ? std::to_string(t[i]) : fmt::format("{}-{}", t[i], t[j]));
    i = j + 1;
  }
  return out;
}

SlurmSubmission submit_slurm_sweep(const SweepPlan& plan, const std::string& sweep_dir,
                                   const SlurmSweepOptions& o) {
  const std::string dir = fs::absolute(sweep_dir).lexically_normal().string();
  if (o.cpus_per_task < 1) throw std::invalid_argument("--cpus-per-task must be at least 1");
  if (o.max_running < 0) throw std::invalid_argument("--max-running must be at least 1");
  const auto tasks = slurm_sweep_tasks(plan, o.shards);
  fs::create_directories(dir);
  const DirectoryLock lock(dir, kSweepLockFile);
  prepare_sweep_directory(dir, plan, o.force);

  ojson record = read_slurm_record(dir);
  if (!record.is_null() && record_shards(record, dir) != o.shards) {
    if (!o.force) {
      throw std::runtime_error(fmt::format(
          "{}: submitted before with --shards {}, now {}: use the same, or --force to discard the shards",
          dir, record_shards(record, dir), o.shards));
    }
    fs::remove_all(fs::path(dir) / "slurm" / "shards");
    record["submissions"] = ojson::array();
  }
  if (record.is_null()) record = {{"shards", o.shards}, {"submissions", ojson::array()}};
  record["shards"] = o.shards;

  // Tasks of earlier submissions still queued or running, and a merge job still queued.
  const std::vector<std::string> jobs = recorded_jobs(record);
  std::set<int> active;
  std::set<std::string> active_arrays;
  bool merge_queued = false;
  std::set<std::string> merge_jobs;
  for (const auto& s : record["submissions"]) {
    if (s.contains("merge_job") && s["merge_job"].is_string()) merge_jobs.insert(s["merge_job"].get<std::string>());
  }
  for (const auto& st : squeue_states(jobs)) {
    if (merge_jobs.count(st.array_job)) {
      merge_queued = true;
    } else if (st.task >= 0) {
      active.insert(st.task);
      active_arrays.insert(st.array_job);
    }
  }

  SlurmSubmission out;
  std::vector<int> missing;
  bool all_merged = fs::exists(fs::path(dir) / "sweep.csv");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const int index = static_cast<int>(i);
    if (active.count(index)) {
      out.active.push_back(index);
      continue;
    }
    const CampaignSpec spec = slurm_task_spec(plan, dir, tasks[i], o.shards);
    if (o.force) discard_other_setups(plan, dir, tasks[i], spec);
    const int total = static_cast<int>(shard_trials(spec).size());
    if (slurm_task_trials_finished(plan, dir, tasks[i], o.shards) == total) {
      ++out.finished;
    } else {
      missing.push_back(index);
    }
    const std::string campaign = plan.campaign_dir(dir, tasks[i].cell, tasks[i].seed);
    for (const auto& t : shard_trials(spec)) all_merged = all_merged && trial_finished(campaign, t);
  }
  if (!out.active.empty()) all_merged = false;

  const fs::path slurm = fs::path(dir) / "slurm";
  fs::create_directories(slurm / "logs");
  write_script(slurm / "task.sh", task_script(o.obsloc, dir));
  write_script(slurm / "merge.sh", merge_script(o.obsloc, dir));
  const std::vector<std::string> common = common_sbatch_args(o);

  ojson submission;
  submission["time"] = utc_now();
  if (!missing.empty()) {
    std::vector<std::string> args{"--job-name=obsloc-sweep",
                                  fmt::format("--array={}{}", array_ranges(missing),
                                              o.max_running > 0 ? fmt::format("%{}", o.max_running) : ""),
                                  fmt::format("--cpus-per-task={}", o.cpus_per_task),
                                  "--output=" + (slurm / "logs" / "task-%A_%a.out").string()};
    args.insert(args.end(), common.begin(), common.end());
    args.push_back((slurm / "task.sh").string());
    out.array_job = sbatch(args);
    out.submitted = missing;
    active_arrays.insert(out.array_job);
    submission["array_job"] = out.array_job;
    submission["tasks"] = missing;
    submission["sbatch"] = args;
  }
  if (!all_merged && (!merge_queued || !missing.empty())) {
    std::vector<std::string> args{"--job-name=obsloc-sweep-merge", "--cpus-per-task=1",
                                  "--output=" + (slurm / "logs" / "merge-%j.out").string()};
    if (!active_arrays.empty()) {
      std::string dep = "--dependency=afterok";
      for (const auto& a : active_arrays) dep += ":" + a;
      args.push_back(dep);
      args.push_back("--kill-on-invalid-dep=yes");
    }
    args.insert(args.end(), common.begin(), common.end());
    args.push_back((slurm / "merge.sh").string());
    try {
      out.merge_job = sbatch(args);
    } catch (const std::runtime_error& e) {
      if (!out.array_job.empty()) {  // keep the record of the array that did go in
        record["submissions"].push_back(submission);
        write_file_atomically((fs::path(dir) / kRecordFile).string(), record.dump(2) + "\n");
      }
      throw;
    }
    submission["merge_job"] = out.merge_job;
    submission["merge_sbatch"] = args;
  }
  if (!out.array_job.empty() || !out.merge_job.empty()) record["submissions"].push_back(submission);
  write_file_atomically((fs::path(dir) / kRecordFile).string(), record.dump(2) + "\n");
  return out;
}

CampaignOutcome run_slurm_sweep_task(const std::string& sweep_dir, int task, int jobs,
                                     const std::function<void(const CampaignProgress&)>& progress) {
  const SweepPlan plan = read_sweep_plan(sweep_dir);
  const ojson record = read_slurm_record(sweep_dir);
  if (record.is_null()) {
    throw std::runtime_error(fmt::format("{}: no {}: not a sweep submitted with --slurm", sweep_dir, kRecordFile));
  }
  const int shards = record_shards(record, sweep_dir);
  const auto tasks = slurm_sweep_tasks(plan, shards);
  if (task < 0 || static_cast<std::size_t>(task) >= tasks.size()) {
    throw std::runtime_error(fmt::format("--slurm-task {}: the sweep in {} has tasks 0..{}", task, sweep_dir,
                                         tasks.size() - 1));
  }
  CampaignSpec spec = slurm_task_spec(plan, sweep_dir, tasks[task], shards);
  spec.jobs = jobs;
  return run_campaign(plan.configs[tasks[task].cell], spec, progress);
}

void merge_slurm_sweep(const std::string& sweep_dir) {
  const SweepPlan plan = read_sweep_plan(sweep_dir);
  const ojson record = read_slurm_record(sweep_dir);
  if (record.is_null()) {
    throw std::runtime_error(fmt::format("{}: no {}: not a sweep submitted with --slurm", sweep_dir, kRecordFile));
  }
  const int shards = record_shards(record, sweep_dir);
  const DirectoryLock lock(sweep_dir, kSweepLockFile);
  const auto tasks = slurm_sweep_tasks(plan, shards);
  std::vector<std::string> incomplete;
  for (std::size_t first = 0; first < tasks.size(); first += static_cast<std::size_t>(shards)) {
    std::vector<std::string> shard_dirs;
    bool complete = true;
    for (int k = 0; k < shards; ++k) {
      const SlurmSweepTask& t = tasks[first + static_cast<std::size_t>(k)];
      const CampaignSpec spec = slurm_task_spec(plan, sweep_dir, t, shards);
      complete = complete && slurm_task_trials_finished(plan, sweep_dir, t, shards) ==
                                 static_cast<int>(shard_trials(spec).size());
      if (fs::exists(fs::path(spec.out_dir) / "campaign-setup.json")) shard_dirs.push_back(spec.out_dir);
    }
    const SlurmSweepTask& t = tasks[first];
    const std::string campaign = plan.campaign_dir(sweep_dir, t.cell, t.seed);
    if (!complete) {
      incomplete.push_back(fmt::format("{}/seed-{} (tasks {}-{})", plan.cells[t.cell].name, t.seed, first,
                                       first + static_cast<std::size_t>(shards) - 1));
      continue;
    }
    if (shard_dirs.empty()) continue;  // every trial was in the campaign directory already
    merge_campaigns(campaign, shard_dirs);
  }
  write_sweep_table(sweep_dir, plan);
  if (!incomplete.empty()) {
    std::string list;
    for (const auto& s : incomplete) list += (list.empty() ? "" : ", ") + s;
    throw std::runtime_error(fmt::format("{}: {} campaigns still lack trials, not merged: {} (sweep.csv "
                                         "written with what is merged)", sweep_dir, incomplete.size(), list));
  }
}

}  // namespace obsloc
