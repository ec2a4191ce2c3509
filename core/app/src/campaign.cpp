// Campaign orchestration: the trial list, workers, resume, shards, summaries.
#include "obsloc/app/campaign.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "obsloc/sim/metrics.hpp"
#include "obsloc/model/rng.hpp"
#include "obsloc/app/directory_lock.hpp"
#include "obsloc/app/parallel_tasks.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/io/json_file.hpp"

namespace obsloc {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

constexpr const char* kSetupFile = "campaign-setup.json";

std::string trial_name(int k) { return fmt::format("trial-{:03d}", k); }

fs::path result_path(const fs::path& dir, const std::string& ctrl, int k) {
  return dir / "results" / ctrl / (trial_name(k) + ".json");
}
fs::path log_path(const fs::path& dir, const std::string& ctrl, int k) {
  return dir / "logs" / ctrl / (trial_name(k) + ".lcmlog");
}

ojson setup_json(const LoadedConfig& config, const CampaignSpec& spec) {
  ojson j;
  j["config_yaml"] = config.yaml;
  j["seed"] = spec.seed;
  j["trials"] = spec.trials;
  j["controllers"] = spec.controllers;
  return j;
}

ojson read_json(const fs::path& path) { return read_json_file(path.string()); }

// What differs between two set-ups, for the refusal message.
std::string setup_difference(const ojson& a, const ojson& b) {
  for (const char* key : {"seed", "trials", "controllers"}) {
    if (a.value(key, ojson()) != b.value(key, ojson())) {
      return fmt::format("'{}' is {} there, {} here", key, a.value(key, ojson()).dump(),
                         b.value(key, ojson()).dump());
    }
  }
  std::istringstream sa(a.value("config_yaml", std::string())),
      sb(b.value("config_yaml", std::string()));
  std::string la, lb;
  while (true) {
    const bool ga = static_cast<bool>(std::getline(sa, la));
    const bool gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga && !gb) break;
    if (la != lb || ga != gb) return fmt::format("config line '{}' there, '{}' here", la, lb);
  }
  return "";
}

// Flattens {"a": {"b": 1}} into {"a_b": 1}, keeping the order.
void flatten(const ojson& j, const std::string& prefix, ojson& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "_" + it.key();
    if (it->is_object()) {
      flatten(*it, key, out);
    } else {
      out[key] = *it;
    }
  }
}

std::string csv_cell(const ojson& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  return v.dump();
}

std::vector<std::pair<std::string, ojson>> read_results(const fs::path& dir) {
  std::vector<std::pair<std::string, ojson>> rows;  // (sort key, result)
  const fs::path results = dir / "results";
  if (!fs::exists(results)) return rows;
  for (const auto& ctrl : fs::directory_iterator(results)) {
    if (!ctrl.is_directory()) continue;
    for (const auto& f : fs::directory_iterator(ctrl.path())) {
      if (f.path().extension() != ".json") continue;
      const std::string key = ctrl.path().filename().string() + "/" + f.path().filename().string();
      rows.emplace_back(key, read_json(f.path()));
    }
  }
  std::sort(rows.begin(), rows.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  return rows;
}

double mean(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

// Per-controller aggregates of the paper's metrics (section 4.2).
// A swarm campaign's figures (swarm_trial.hpp): every follower converged, the slowest
// follower's convergence time, the RMSE pooled over trials and followers, the mean NEES.
ojson aggregate_swarm(const std::vector<const ojson*>& results) {
  ojson agg;
  agg["trials"] = results.size();
  std::vector<double> t;
  double nees = 0.0;
  for (const ojson* r : results) {
    if ((*r)["converged"].get<bool>()) t.push_back((*r)["t_conv_slowest"].get<double>());
    nees += (*r)["nees_mean"].get<double>();
  }
  agg["converged_all_followers"] = t.size();
  agg["t_conv_slowest_mean"] = t.empty() ? ojson() : ojson(mean(t));
  agg["t_conv_slowest_median"] = t.empty() ? ojson() : ojson(percentile(t, 0.5));
  agg["t_conv_slowest_max"] = t.empty() ? ojson() : ojson(*std::max_element(t.begin(), t.end()));
  for (const char* a : {"x", "y", "psi"}) {
    double sq = 0.0;
    for (const ojson* r : results) sq += std::pow((*r)["rmse_pooled"][a].get<double>(), 2);
    agg["rmse_last5_pooled"][a] = results.empty() ? ojson() : ojson(std::sqrt(sq / results.size()));
  }
  agg["nees_mean"] = results.empty() ? ojson() : ojson(nees / results.size());
  // The formation task: the followers' distances to their slots over the last window, pooled
  // over the trials that have them, and the largest.
  double track_sq = 0.0, track_max = 0.0;
  std::size_t tracked = 0;
  for (const ojson* r : results) {
    if (!r->contains("tracking") || (*r)["tracking"]["rmse_last5"].is_null()) continue;
    track_sq += std::pow((*r)["tracking"]["rmse_last5"].get<double>(), 2);
    track_max = std::max(track_max, (*r)["tracking"]["max_last5"].get<double>());
    ++tracked;
  }
  agg["tracking_rmse_last5_pooled"] = tracked ? ojson(std::sqrt(track_sq / tracked)) : ojson();
  agg["tracking_max_last5"] = tracked ? ojson(track_max) : ojson();
  return agg;
}

ojson aggregate(const std::vector<const ojson*>& results) {
  if (!results.empty() && results.front()->contains("robots")) return aggregate_swarm(results);
  ojson agg;
  agg["trials"] = results.size();
  int all_converged = 0;
  for (const ojson* r : results) all_converged += (*r)["converged"].get<bool>() ? 1 : 0;
  agg["converged_all_axes"] = all_converged;
  for (const char* a : {"x", "y", "psi"}) {
    std::vector<double> t;
    int never = 0;
    double sq = 0.0;
    for (const ojson* r : results) {
      const ojson& tc = (*r)["t_conv"][a];
      if (tc.is_null()) {
        ++never;
      } else {
        t.push_back(tc.get<double>());
      }
      const double rm = (*r)["rmse_last5"][a].get<double>();
      sq += rm * rm;
    }
    ojson ax;
    // Convergence times over the trials that converged on this axis.
    ax["t_conv_mean"] = t.empty() ? ojson() : ojson(mean(t));
    ax["t_conv_median"] = t.empty() ? ojson() : ojson(percentile(t, 0.5));
    ax["t_conv_max"] = t.empty() ? ojson() : ojson(*std::max_element(t.begin(), t.end()));
    ax["never_converged"] = never;
    // Every trial has the same number of samples in the window: pooled RMSE.
    ax["rmse_last5_pooled"] = results.empty() ? ojson() : ojson(std::sqrt(sq / results.size()));
    agg[a] = ax;
  }
  std::vector<double> med, p99, mx;
  int failures = 0;
  for (const ojson* r : results) {
    const ojson& s = (*r)["solve_ms"];
    if (!s["median"].is_null()) {
      med.push_back(s["median"].get<double>());
      p99.push_back(s["p99"].get<double>());
      mx.push_back(s["max"].get<double>());
    }
    failures += (*r)["solver_failures"].get<int>();
  }
  ojson solve;
  solve["median_of_trial_medians"] = med.empty() ? ojson() : ojson(percentile(med, 0.5));
  solve["max_of_trial_p99"] = p99.empty() ? ojson() : ojson(*std::max_element(p99.begin(), p99.end()));
  solve["max"] = mx.empty() ? ojson() : ojson(*std::max_element(mx.begin(), mx.end()));
  agg["solve_ms"] = solve;
  agg["solver_failures"] = failures;
  return agg;
}

// Puts `from` at `to` (replacing what is there) as a hard link, or a copy where the two are
// on different file systems or links are refused; through `to`.part and a rename, so `to` is
// never half there.
void link_or_copy(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (fs::equivalent(from, to, ec)) return;  // linked by an earlier merge (rename would keep .part)
  const fs::path part = to.string() + ".part";
  fs::remove(part, ec);
  fs::create_hard_link(from, part, ec);
  if (ec) fs::copy_file(from, part, fs::copy_options::overwrite_existing);
  fs::rename(part, to);
}

void prepare_directory(const fs::path& dir, const ojson& setup, bool force) {
  const fs::path setup_path = dir / kSetupFile;
  if (fs::exists(setup_path)) {
    const ojson existing = read_json(setup_path);
    const std::string diff = setup_difference(existing, setup);
    if (!diff.empty()) {
      if (!force) {
        throw std::runtime_error(fmt::format(
            "{}: this directory holds a campaign of another set-up ({}); use another --out, "
            "or --force to discard its results",
            dir.string(), diff));
      }
      fs::remove_all(dir / "results");
      fs::remove_all(dir / "logs");
      fs::remove(dir / "summary.csv");
      fs::remove(dir / "campaign.json");
    }
  }
  fs::create_directories(dir);
  write_file_atomically(setup_path.string(), setup.dump(2) + "\n");
}

}  // namespace

std::vector<CampaignTrial> shard_trials(const CampaignSpec& spec) {
  std::vector<CampaignTrial> out;
  for (int k = 0; k < spec.trials; ++k) {
    if (k % spec.shard_count != spec.shard_index - 1) continue;
    for (const auto& c : spec.controllers) out.push_back({c, k});
  }
  return out;
}

bool trial_finished(const std::string& dir, const CampaignTrial& trial) {
  const fs::path root(dir);
  return fs::exists(result_path(root, trial.controller, trial.trial)) &&
         fs::exists(log_path(root, trial.controller, trial.trial));
}

struct OpenCampaign::Parts {
  LoadedConfig config;
  CampaignSpec spec;
  DirectoryLock lock;
  Parts(const LoadedConfig& c, const CampaignSpec& s) : config(c), spec(s), lock(s.out_dir) {}
};

OpenCampaign::OpenCampaign(const LoadedConfig& config, const CampaignSpec& spec) {
  if (spec.trials < 1) throw std::invalid_argument("--trials must be at least 1");
  if (spec.shard_count < 1 || spec.shard_index < 1 || spec.shard_index > spec.shard_count) {
    throw std::invalid_argument(
        fmt::format("--shard {}/{}: K must be in 1..N", spec.shard_index, spec.shard_count));
  }
  const fs::path root(spec.out_dir);
  fs::create_directories(root);
  parts_ = std::make_unique<Parts>(config, spec);  // the lock: before anything else is written
  prepare_directory(root, setup_json(config, spec), spec.force);
  for (const auto& c : spec.controllers) {
    fs::create_directories(root / "results" / c);
    fs::create_directories(root / "logs" / c);
  }
  for (const CampaignTrial& t : shard_trials(spec)) {
    if (trial_finished(spec.out_dir, t)) {
      ++skipped_;
    } else {
      pending_.push_back(t);
    }
  }
}

OpenCampaign::~OpenCampaign() = default;

const std::string& OpenCampaign::dir() const { return parts_->spec.out_dir; }

void OpenCampaign::run(std::size_t i) const {
  const CampaignTrial& job = pending_.at(i);
  const fs::path root(parts_->spec.out_dir);
  TrialSpec t;
  t.controller = job.controller;
  t.seed = trial_seed(parts_->spec.seed, job.trial);
  t.trial_index = job.trial;
  t.log_path = log_path(root, job.controller, job.trial).string();
  // The result goes last: a result file means the log is whole.
  if (parts_->config.config.sim.robots > 2) {
    write_file_atomically(result_path(root, job.controller, job.trial).string(),
                     to_json(run_swarm_trial(parts_->config, t)).dump(2) + "\n");
  } else {
    write_file_atomically(result_path(root, job.controller, job.trial).string(),
                     to_json(run_trial(parts_->config, t)).dump(2) + "\n");
  }
}

std::string OpenCampaign::trial_label(std::size_t i) const {
  return pending_.at(i).controller + " " + trial_name(pending_.at(i).trial);
}

CampaignOutcome run_campaign(const LoadedConfig& config, const CampaignSpec& spec,
                             const std::function<void(const CampaignProgress&)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  const OpenCampaign campaign(config, spec);
  std::mutex mutex;
  CampaignProgress state;
  state.total = static_cast<int>(campaign.pending().size());
  state.skipped = campaign.skipped();
  run_tasks_in_parallel(spec.jobs, campaign.pending().size(), [&](std::size_t i) {
    campaign.run(i);
    std::lock_guard<std::mutex> lock(mutex);
    ++state.done;
    state.elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.last = campaign.trial_label(i);
    if (progress) progress(state);
  });

  CampaignOutcome outcome;
  outcome.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  outcome.ran = static_cast<int>(campaign.pending().size());
  outcome.skipped = campaign.skipped();
  write_campaign_summary(spec.out_dir, outcome.wall_s);
  return outcome;
}

std::vector<nlohmann::ordered_json> read_campaign_results(const std::string& dir) {
  std::vector<nlohmann::ordered_json> out;
  for (auto& row : read_results(fs::path(dir))) out.push_back(std::move(row.second));
  return out;
}

void write_campaign_summary(const std::string& dir_name, double wall_s) {
  const fs::path dir(dir_name);
  const ojson setup = read_json(dir / kSetupFile);
  const auto rows = read_results(dir);

  // summary.csv: controller, trial, seed, then the flattened sim --json numbers.
  std::vector<std::string> columns{"controller", "trial", "seed"};
  std::vector<ojson> flat;
  for (const auto& row : rows) {
    ojson f;
    flatten(row.second, "", f);
    for (auto it = f.begin(); it != f.end(); ++it) {
      if (std::find(columns.begin(), columns.end(), it.key()) == columns.end()) {
        columns.push_back(it.key());
      }
    }
    flat.push_back(std::move(f));
  }
  std::string csv = fmt::format("{}\n", fmt::join(columns, ","));
  for (const auto& f : flat) {
    std::vector<std::string> cells;
    for (const auto& c : columns) cells.push_back(f.contains(c) ? csv_cell(f[c]) : "");
    csv += fmt::format("{}\n", fmt::join(cells, ","));
  }
  write_file_atomically((dir / "summary.csv").string(), csv);

  ojson campaign;
  campaign["obsloc_version"] = obsloc_version();
  campaign["seed"] = setup["seed"];
  campaign["trials"] = setup["trials"];
  campaign["controllers"] = setup["controllers"];
  campaign["config_yaml"] = setup["config_yaml"];
  std::map<std::string, std::vector<const ojson*>> by_controller;
  double trial_wall = 0.0;
  for (const auto& row : rows) {
    by_controller[row.second["controller"].get<std::string>()].push_back(&row.second);
    trial_wall += row.second["wall_s"].get<double>();
  }
  ojson aggregates = ojson::object();
  for (const auto& c : setup["controllers"]) {
    const std::string name = c.get<std::string>();
    aggregates[name] = aggregate(by_controller[name]);
  }
  campaign["aggregates"] = aggregates;
  campaign["trials_done"] = rows.size();
  campaign["wall_s"] = wall_s;
  campaign["trial_wall_s_sum"] = trial_wall;
  write_file_atomically((dir / "campaign.json").string(), campaign.dump(2) + "\n");
}

void merge_campaigns(const std::string& out_dir, const std::vector<std::string>& shard_dirs) {
  if (shard_dirs.empty()) throw std::invalid_argument("merge: no shard directories given");
  const fs::path out(out_dir);
  ojson setup;
  double wall = 0.0;
  std::optional<DirectoryLock> lock;  // as a campaign's run: no two writers into `out`
  for (const auto& s : shard_dirs) {
    const fs::path shard(s);
    if (!fs::exists(shard / kSetupFile)) {
      throw std::runtime_error(fmt::format("{}: not a campaign directory (no {})", s, kSetupFile));
    }
    const ojson this_setup = read_json(shard / kSetupFile);
    if (setup.is_null()) {
      setup = this_setup;
      fs::create_directories(out);
      lock.emplace(out.string());
      prepare_directory(out, setup, false);
    } else {
      const std::string diff = setup_difference(setup, this_setup);
      if (!diff.empty()) {
        throw std::runtime_error(fmt::format("merge: {} is a campaign of another set-up ({})", s, diff));
      }
    }
    if (fs::exists(shard / "campaign.json")) wall = std::max(wall, read_json(shard / "campaign.json").value("wall_s", 0.0));
    for (const char* sub : {"results", "logs"}) {
      if (!fs::exists(shard / sub)) continue;
      for (const auto& f : fs::recursive_directory_iterator(shard / sub)) {
        if (!f.is_regular_file()) continue;
        const std::string ext = f.path().extension().string();
        if (ext != ".json" && ext != ".lcmlog") continue;  // no partial files
        const fs::path target = out / fs::relative(f.path(), shard);
        fs::create_directories(target.parent_path());
        if (fs::equivalent(shard, out)) continue;
        link_or_copy(f.path(), target);
      }
    }
  }
  write_campaign_summary(out_dir, wall);
}


std::uint64_t trial_seed(std::uint64_t campaign_seed, int trial) {
  return mix_seed(campaign_seed, 0x10000ull + static_cast<std::uint64_t>(trial));
}

}  // namespace obsloc
