// A sweep: every cell of a sweep definition (sweep_definition.hpp) on every campaign seed, each
// (cell, seed) an ordinary campaign directory DIR/cells/<cell>/seed-<S>, all their trials run
// in one pool of --jobs threads, resumable; DIR/sweep.json holds the definition and
// DIR/sweep.csv the headline metrics (sweep_table.hpp). Also the dry run's cost estimate.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "obsloc/app/campaign.hpp"
#include "obsloc/app/sweep_definition.hpp"

namespace obsloc {

// DIR/sweep.lock: held (directory_lock.hpp) by whatever writes the sweep's own files.
inline constexpr const char* kSweepLockFile = "sweep.lock";

struct SweepRun {
  std::string out_dir;
  int jobs = 0;        // parallel trials across the whole sweep; 0: one per core
  bool force = false;  // accept a DIR made by another definition (see run_sweep)
};

struct SweepOutcome {
  double wall_s = 0.0;
  int ran = 0;        // trials run now
  int skipped = 0;    // finished in an earlier run
  int campaigns = 0;  // cells x seeds
};

// Runs (or resumes) the sweep into run.out_dir. Takes DIR's lock (DIR/sweep.lock) first, then
// compares DIR/sweep.json with the plan: another definition (other sets, base config, seeds,
// trials, controllers or robots) is refused with what differs unless run.force, which removes
// the cell and seed directories the new definition does not have and lets each campaign
// discard its results if its own set-up differs (campaigns the definitions share are kept:
// more seeds add to the finished ones). A non-empty DIR without sweep.json is refused unless
// run.force. Another baseline alone is accepted (sweep.json is rewritten). Then every campaign
// is opened (its lock held until the end: one file descriptor each; the soft limit of open
// files is raised to what that needs, an error if the hard limit is lower), and the unfinished trials
// of all of them are run in one pool; a campaign's summary.csv and campaign.json are written
// as soon as its last trial ends (campaign.json's wall_s: the sweep's wall time then), and
// sweep.csv at the end. Trial k of campaign seed S flies the same truth and noise in every cell
// and for any run.jobs. Throws std::runtime_error (finished trials stay on disk).
SweepOutcome run_sweep(const SweepPlan& plan, const SweepRun& run,
                       const std::function<void(const CampaignProgress&)>& progress);

// The sweep directory's definition checked against the plan, then written (DIR/sweep.json),
// by run_sweep and by a Slurm submission, with DIR's lock held: another definition is refused
// naming what differs unless `force`, which removes the cell, seed and shard directories the
// plan does not have; a non-empty DIR without sweep.json is refused unless `force`.
void prepare_sweep_directory(const std::string& dir, const SweepPlan& plan, bool force);

// The plan of the sweep in DIR, read back from DIR/sweep.json and checked as plan_sweep checks
// it. Throws std::runtime_error naming the file when DIR holds no sweep or an unreadable one.
SweepPlan read_sweep_plan(const std::string& dir);

// The dry run's cost estimate: one trial (trial 0 of the first seed) per controller of every
// cell, flown in memory (no log, nothing written), timed on the wall clock, one at a time.
struct SweepCalibration {
  std::vector<std::vector<double>> trial_s;  // [cell][controller]: seconds of one trial
  double core_hours = 0.0;  // sum over cells and controllers of trial_s x seeds x trials / 3600
  double calibration_s = 0.0;  // what the calibration itself took
};
SweepCalibration calibrate_sweep(const SweepPlan& plan);

}  // namespace obsloc
