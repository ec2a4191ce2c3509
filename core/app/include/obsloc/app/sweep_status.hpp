// What a sweep directory holds and, for a sweep submitted to Slurm, where each array task is:
// finished, running, queued, failed or never submitted, from the files and squeue (sacct where
// the cluster keeps accounting).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace obsloc {

struct SweepCampaignStatus {
  std::string cell;
  std::uint64_t seed = 0;
  int finished = 0;        // trials on disk (campaign directory or its shards)
  int trials = 0;          // trials x controllers
  bool merged = false;     // every trial in the campaign directory and its summary.csv written
};

struct SlurmTaskStatus {
  int task = 0;
  std::string campaign;    // "<cell>/seed-<S> shard K/N"
  int finished = 0, trials = 0;
  // finished, running, queued, failed, not submitted; with sacct, its state (timeout, ...)
  std::string state;
  std::string detail;      // squeue's reason, or the task's log file
};

struct SweepStatus {
  std::string dir;
  int trials_finished = 0, trials = 0;
  std::vector<SweepCampaignStatus> campaigns;
  bool sweep_csv = false;          // DIR/sweep.csv written
  // A Slurm sweep: its tasks and the last submission's merge job.
  bool slurm = false;
  int shards = 0;
  bool accounting = false;         // sacct answered
  std::vector<SlurmTaskStatus> tasks;
  std::string merge_job, merge_state;  // merge_state: queued (reason), running, done, failed, none
};

// Reads DIR (sweep.json, the campaigns, DIR/slurm/slurm.json) and asks squeue and sacct
// about the recorded jobs. Takes no lock and writes nothing. Throws std::runtime_error for a
// DIR that is no sweep, or when squeue fails for a Slurm sweep.
SweepStatus sweep_status(const std::string& dir);

}  // namespace obsloc
