// A sweep on a Slurm cluster: one job array whose task I flies one shard of one (cell, seed)
// campaign into a directory of its own, then one job, dependent on the array (afterok), that
// merges every campaign's shards into the sweep's campaign directories and writes sweep.csv.
// The layout under DIR (next to what a local sweep writes, which the merge completes):
//   DIR/slurm/slurm.json    the shard count and every submission (job ids, tasks, sbatch args)
//   DIR/slurm/task.sh       the array's batch script; merge.sh the merge job's
//   DIR/slurm/logs/         task-<job>_<task>.out, merge-<job>.out
//   DIR/slurm/shards/<cell>/seed-<S>/shard-<K>-of-<N>/   an ordinary campaign directory (--shard K/N)
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "obsloc/app/campaign.hpp"
#include "obsloc/app/sweep_definition.hpp"

namespace obsloc {

// Array task I of a sweep of S shards: cell-major, then seed, then shard.
struct SlurmSweepTask {
  std::size_t cell = 0;
  std::uint64_t seed = 0;
  int shard = 1;  // K of K/N, 1-based
};
std::vector<SlurmSweepTask> slurm_sweep_tasks(const SweepPlan& plan, int shards);

// The campaign a task runs: its shard directory, the sweep's controllers, trials and seed,
// shard K/N.
CampaignSpec slurm_task_spec(const SweepPlan& plan, const std::string& sweep_dir,
                             const SlurmSweepTask& task, int shards);

// How many of a task's trials (shard_trials of its spec) are finished, in its shard directory
// or already in the campaign directory (a local run into the same sweep). Only reads.
int slurm_task_trials_finished(const SweepPlan& plan, const std::string& sweep_dir,
                               const SlurmSweepTask& task, int shards);

// DIR/slurm/slurm.json (shards, submissions), or null when no Slurm submission was made.
nlohmann::ordered_json read_slurm_record(const std::string& sweep_dir);

struct SlurmSweepOptions {
  int shards = 1;          // shards a campaign
  int cpus_per_task = 1;   // --cpus-per-task, and the task's --jobs
  std::string partition;   // empty: the cluster's default
  std::string time;        // --time of each task, empty: the partition's default
  int max_running = 0;     // the array's %K throttle; 0: none
  std::vector<std::string> sbatch_args;  // passed to both sbatch calls as given
  std::string obsloc;      // the obsloc executable the jobs run (an absolute path)
  bool force = false;      // as a local sweep's --force; also allows another shard count
};

struct SlurmSubmission {
  std::vector<int> submitted;   // array tasks submitted now
  std::vector<int> active;      // tasks still pending or running from earlier submissions
  int finished = 0;             // tasks whose trials are all on disk
  std::string array_job;        // empty when no task was submitted
  std::string merge_job;        // empty when no merge was needed or one is queued already
};

// Submits what the sweep in DIR still lacks: takes DIR's lock, checks and writes
// DIR/sweep.json as a local sweep does (another definition refused unless force), asks squeue
// which tasks of earlier submissions are still queued or running, writes the two batch
// scripts, then submits one array of the tasks neither finished nor queued (throttled with
// %max_running) and a merge job depending on it and on the queued ones (afterok,
// --kill-on-invalid-dep=yes), and records the submission in DIR/slurm/slurm.json. Nothing is
// submitted when everything is finished and merged. Another shard count than the earlier
// submissions' is refused unless force (which discards the shards). Throws
// std::runtime_error with sbatch's or squeue's message; a failed submission records nothing.
SlurmSubmission submit_slurm_sweep(const SweepPlan& plan, const std::string& sweep_dir,
                                   const SlurmSweepOptions& options);

// What array task `task` runs (task.sh calls `obsloc sweep --slurm-task I`): the sweep's plan
// read back from DIR/sweep.json, the shard count from DIR/slurm/slurm.json, then that shard's
// campaign, resumed, with `jobs` threads. Throws std::runtime_error for a task index out of
// range or a DIR that is no submitted Slurm sweep.
CampaignOutcome run_slurm_sweep_task(const std::string& sweep_dir, int task, int jobs,
                                     const std::function<void(const CampaignProgress&)>& progress);

// What the merge job runs (`obsloc sweep --slurm-merge`): with DIR's lock, merges every
// campaign whose shards are all finished into its campaign directory (merge_campaigns: hard
// links), then writes sweep.csv. Throws std::runtime_error naming the campaigns still
// missing trials (after merging and writing what is complete).
void merge_slurm_sweep(const std::string& sweep_dir);

// "0-3,5,7-9": sorted distinct task indices as sbatch's --array takes them.
std::string array_ranges(const std::vector<int>& tasks);

}  // namespace obsloc
