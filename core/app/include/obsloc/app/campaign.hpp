// A Monte Carlo campaign: paired trials of several controllers, run in parallel,
// resumable after an interruption, and shardable across machines.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/io/config.hpp"

namespace obsloc {

struct CampaignSpec {
  std::string out_dir;
  std::vector<std::string> controllers{"nmpc", "random"};
  int trials = 30;
  std::uint64_t seed = 1;
  int jobs = 0;           // 0: one per core
  int shard_index = 1;    // K of K/N, 1-based
  int shard_count = 1;    // N of K/N
  bool force = false;     // accept an existing DIR made with another set-up (wipes it)
};

// Trial k's seed: derived from the campaign seed and k alone, so that every controller
// flies trial k with the same truth and noise whatever the job count, shard or order.
std::uint64_t trial_seed(std::uint64_t campaign_seed, int trial);

struct CampaignProgress {
  int done = 0;         // trials finished in this run (skipped ones not counted)
  int total = 0;        // trials this run has to do
  int skipped = 0;      // finished in an earlier run
  double elapsed_s = 0.0;
  std::string last;     // e.g. "nmpc trial-007"
};

struct CampaignOutcome {
  double wall_s = 0.0;
  int ran = 0;
  int skipped = 0;
};

// One trial of a campaign: trial index k of one controller.
struct CampaignTrial {
  std::string controller;
  int trial = 0;
};

// The trials of shard K/N of a campaign: trial k belongs to shard (k mod N) + 1; each trial
// index once per controller, ordered by trial, then controller.
std::vector<CampaignTrial> shard_trials(const CampaignSpec& spec);

// Whether a trial of the campaign directory is finished: its result and its log exist (the
// result is written last). Only reads; takes no lock.
bool trial_finished(const std::string& dir, const CampaignTrial& trial);

// A campaign directory opened to run into, what run_campaign is made of (a sweep opens many
// and runs all their trials in one pool): DIR's lock taken (directory_lock.hpp) before
// anything is written, its set-up checked against the spec (refused, or wiped with
// spec.force) and written, and the trials of this shard still to run listed (a trial whose
// result and log exist is finished). spec.jobs is not used. Throws as run_campaign does.
class OpenCampaign {
 public:
  OpenCampaign(const LoadedConfig& config, const CampaignSpec& spec);
  ~OpenCampaign();
  OpenCampaign(const OpenCampaign&) = delete;
  OpenCampaign& operator=(const OpenCampaign&) = delete;

  const std::vector<CampaignTrial>& pending() const { return pending_; }
  int skipped() const { return skipped_; }  // finished in an earlier run
  const std::string& dir() const;
  // Flies pending()[i] and writes its log, then its result; distinct i may run concurrently.
  void run(std::size_t i) const;
  std::string trial_label(std::size_t i) const;  // e.g. "nmpc trial-007"

 private:
  struct Parts;
  std::unique_ptr<Parts> parts_;
  std::vector<CampaignTrial> pending_;
  int skipped_ = 0;
};

// Runs (or resumes) the campaign into spec.out_dir. First takes DIR's advisory lock
// (flock on DIR/campaign.lock, holding the PID; the kernel drops it with the process): a
// second run into DIR meanwhile throws std::runtime_error at once, naming the holder's PID,
// before writing anything. Throws std::runtime_error when DIR was made with another
// configuration (unless force) or on I/O failure; every trial that finished before a failure
// stays on disk.
CampaignOutcome run_campaign(const LoadedConfig& config, const CampaignSpec& spec,
                             const std::function<void(const CampaignProgress&)>& progress);

// Joins shard directories into out_dir (holding its lock, as run_campaign does); refuses
// shards of different set-ups. A trial's files are hard-linked into out_dir (copied where
// out_dir is on another file system): the shards keep theirs without doubling the disk used.
void merge_campaigns(const std::string& out_dir, const std::vector<std::string>& shard_dirs);

// The trial results (each results/<controller>/trial-NNN.json, the `sim --json` object) of a
// campaign directory, ordered by controller, then trial.
std::vector<nlohmann::ordered_json> read_campaign_results(const std::string& dir);

// Rewrites summary.csv and campaign.json of a campaign directory from its trial results.
void write_campaign_summary(const std::string& dir, double wall_s);

}  // namespace obsloc
