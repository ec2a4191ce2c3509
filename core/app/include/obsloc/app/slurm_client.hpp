// The Slurm commands a sweep uses, run as programs: sbatch to submit a batch script, squeue
// (and sacct, where the cluster keeps accounting) for the states of array tasks.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace obsloc {

// One array task of a job as the scheduler reports it.
struct SlurmTaskState {
  std::string array_job;  // the array's job id, "1234"
  int task = -1;          // SLURM_ARRAY_TASK_ID
  std::string state;      // PENDING, RUNNING, COMPLETED, FAILED, TIMEOUT, CANCELLED, ...
  std::string reason;     // squeue's reason (Dependency, Resources, JobArrayTaskLimit, ...)
};

// `sbatch --parsable ARGS...`: the job id it printed ("1234" of "1234;cluster"). Throws
// std::runtime_error with sbatch's own message when it fails or prints no job id.
std::string sbatch(const std::vector<std::string>& args);

// `squeue --me --array` of this user's jobs, those of `jobs` (job ids, an array's or a single
// job's) that are still pending or running; a job that is not a task of an array has task -1.
// Throws std::runtime_error with squeue's message when it fails.
std::vector<SlurmTaskState> squeue_states(const std::vector<std::string>& jobs);

// `sacct` of the jobs, every task's final or current state; std::nullopt when the cluster
// keeps no accounting (sacct fails), so the caller falls back on squeue and its own files.
std::optional<std::vector<SlurmTaskState>> sacct_states(const std::vector<std::string>& jobs);

// The parsers of the two commands' output, "ARRAYJOB|TASK|STATE|REASON" lines (squeue
// --format=%F|%K|%T|%r; a task of "N/A" is -1) and "JOBID|STATE" lines (sacct --parsable2:
// "1234_5|FAILED", "1234_[6-9%2]|PENDING" expanded to tasks 6..9, "1234|COMPLETED",
// "CANCELLED by 0" kept as CANCELLED; steps "1234_5.batch" skipped). Throw
// std::runtime_error naming the line they cannot read.
std::vector<SlurmTaskState> parse_squeue(const std::string& out);
std::vector<SlurmTaskState> parse_sacct(const std::string& out);

}  // namespace obsloc
