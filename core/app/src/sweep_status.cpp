// The sweep's status: trials counted on disk, the recorded jobs looked up in squeue and sacct,
// each task's state the first of: finished on disk, in the queue, sacct's word, submitted but
// gone (failed), never submitted.
#include "obsloc/app/sweep_status.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "obsloc/app/campaign.hpp"
#include "obsloc/app/slurm_client.hpp"
#include "obsloc/app/sweep.hpp"
#include "obsloc/app/sweep_slurm.hpp"

namespace obsloc {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string queue_state(const SlurmTaskState& s) {
  if (s.state == "RUNNING" || s.state == "COMPLETING") return "running";
  if (s.state == "PENDING") return "queued";
  return lower(s.state);
}

}  // namespace

SweepStatus sweep_status(const std::string& dir) {
  const SweepPlan plan = read_sweep_plan(dir);
  const auto& d = plan.definition;
  SweepStatus st;
  st.dir = dir;
  st.sweep_csv = fs::exists(fs::path(dir) / "sweep.csv");
  const ojson record = read_slurm_record(dir);
  st.slurm = !record.is_null();
  st.shards = st.slurm ? record.value("shards", 1) : 1;

  const auto tasks = slurm_sweep_tasks(plan, st.shards);
  for (std::size_t cell = 0; cell < plan.cells.size(); ++cell) {
    for (const std::uint64_t seed : d.seeds) {
      SweepCampaignStatus c;
      c.cell = plan.cells[cell].name;
      c.seed = seed;
      const std::string campaign = plan.campaign_dir(dir, cell, seed);
      bool all_in_campaign = true;
      for (const auto& t : tasks) {
        if (t.cell != cell || t.seed != seed) continue;
        const CampaignSpec spec = slurm_task_spec(plan, dir, t, st.shards);
        for (const auto& trial : shard_trials(spec)) {
          const bool in_campaign = trial_finished(campaign, trial);
          all_in_campaign = all_in_campaign && in_campaign;
          c.finished += in_campaign || trial_finished(spec.out_dir, trial);
          ++c.trials;
        }
      }
      c.merged = all_in_campaign && fs::exists(fs::path(campaign) / "summary.csv");
      st.trials_finished += c.finished;
      st.trials += c.trials;
      st.campaigns.push_back(c);
    }
  }
  if (!st.slurm) return st;

  // The jobs of every submission, the latest submission of each task, the last merge job.
  std::vector<std::string> jobs;
  std::map<int, std::string> task_job;
  for (const auto& s : record.value("submissions", ojson::array())) {
    if (s.contains("array_job")) {
      const std::string job = s["array_job"].get<std::string>();
      jobs.push_back(job);
      for (const auto& t : s.value("tasks", ojson::array())) task_job[t.get<int>()] = job;
    }
    if (s.contains("merge_job")) {
      st.merge_job = s["merge_job"].get<std::string>();
      jobs.push_back(st.merge_job);
    }
  }
  std::map<std::pair<std::string, int>, SlurmTaskState> queued, accounted;
  for (const auto& q : squeue_states(jobs)) queued[{q.array_job, q.task}] = q;
  if (const auto acct = sacct_states(jobs)) {
    st.accounting = true;
    for (const auto& a : *acct) accounted[{a.array_job, a.task}] = a;
  }

  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const int index = static_cast<int>(i);
    SlurmTaskStatus ts;
    ts.task = index;
    ts.campaign = fmt::format("{}/seed-{} shard {}/{}", plan.cells[tasks[i].cell].name, tasks[i].seed,
                              tasks[i].shard, st.shards);
    ts.trials = static_cast<int>(shard_trials(slurm_task_spec(plan, dir, tasks[i], st.shards)).size());
    ts.finished = slurm_task_trials_finished(plan, dir, tasks[i], st.shards);
    const auto job = task_job.find(index);
    const std::string log = job == task_job.end()
                                ? ""
                                : fmt::format("{}/slurm/logs/task-{}_{}.out", dir, job->second, index);
    const auto q = job == task_job.end() ? queued.end() : queued.find({job->second, index});
    const auto a = job == task_job.end() ? accounted.end() : accounted.find({job->second, index});
    if (ts.finished == ts.trials) {
      ts.state = "finished";
    } else if (q != queued.end()) {
      ts.state = queue_state(q->second);
      ts.detail = q->second.reason == "None" ? "" : q->second.reason;
    } else if (a != accounted.end() && a->second.state != "COMPLETED") {
      ts.state = lower(a->second.state);
      ts.detail = log;
    } else if (job != task_job.end()) {
      ts.state = "failed";  // submitted, gone from the queue, trials missing
      ts.detail = log;
    } else {
      ts.state = "not submitted";
    }
    st.tasks.push_back(ts);
  }

  if (st.merge_job.empty()) {
    st.merge_state = "none";
  } else if (const auto q = queued.find({st.merge_job, -1}); q != queued.end()) {
    st.merge_state = queue_state(q->second) + (q->second.reason == "None" ? "" : " (" + q->second.reason + ")");
  } else if (st.sweep_csv && std::all_of(st.campaigns.begin(), st.campaigns.end(),
                                         [](const SweepCampaignStatus& c) { return c.merged; })) {
    st.merge_state = "done";
  } else {
    st.merge_state = fmt::format("did not run or failed (a task failed, or see {}/slurm/logs/merge-{}.out)", dir,
                                 st.merge_job);
  }
  return st;
}

}  // namespace obsloc
