// `obsloc campaign` / `obsloc merge`.
#include "cmd_campaign.hpp"

#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "obsloc/app/campaign.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc::tools {

void add_campaign_options(CLI::App& cmd, CampaignOptions& o) {
  cmd.add_option("--out", o.out, "campaign directory")->required();
  cmd.add_option("--controllers", o.controllers, "comma-separated: nmpc,random")
      ->capture_default_str();
  cmd.add_option("--trials", o.trials, "trials per controller")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd.add_option("--seed", o.seed, "campaign seed")->capture_default_str();
  cmd.add_option("--jobs", o.jobs, "parallel trials (default: number of cores)")
      ->check(CLI::Range(1, 1024));
  cmd.add_option("--shard", o.shard, "K/N: run the K-th of N deterministic subsets (K in 1..N)")
      ->capture_default_str();
  cmd.add_option("--scenario", o.scenario, "localize or formation (overrides task.scenario)")
      ->check(CLI::IsMember({"localize", "formation"}));
  cmd.add_option("--config", o.config, "YAML file overriding any subset of the default")
      ->check(CLI::ExistingFile);
  add_swarm_options(cmd, o.swarm);
  cmd.add_flag("--force", o.force, "reuse a DIR made with another set-up, discarding its results");
}

void add_merge_options(CLI::App& cmd, MergeOptions& o) {
  cmd.add_option("out", o.out, "merged campaign directory")->required();
  cmd.add_option("shards", o.shards, "shard directories")->required()->check(CLI::ExistingDirectory);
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

}  // namespace

std::function<void(const CampaignProgress&)> campaign_progress_printer() {
  const bool tty = isatty(STDERR_FILENO) != 0;
  return [tty](const CampaignProgress& p) {
    const double eta = p.done > 0 ? p.elapsed_s / p.done * (p.total - p.done) : 0.0;
    if (tty) {
      std::fprintf(stderr, "\r[%d/%d] %.1f s elapsed, ETA %.0f s   ", p.done, p.total, p.elapsed_s, eta);
      if (p.done == p.total) std::fprintf(stderr, "\n");
    } else {
      std::fprintf(stderr, "[%d/%d] %s done, %.1f s elapsed, ETA %.0f s\n", p.done, p.total,
                   p.last.c_str(), p.elapsed_s, eta);
    }
    std::fflush(stderr);
  };
}

int run_campaign(const CampaignOptions& o) {
  CampaignSpec spec;
  spec.out_dir = o.out;
  spec.controllers = split(o.controllers, ',');
  for (const auto& c : spec.controllers) {
    if (c != "nmpc" && c != "random") {
      std::cerr << fmt::format("obsloc: --controllers: unknown controller '{}' (nmpc, random)\n", c);
      return 2;
    }
  }
  if (spec.controllers.empty()) {
    std::cerr << "obsloc: --controllers: none given\n";
    return 2;
  }
  spec.trials = o.trials;
  spec.seed = o.seed;
  spec.jobs = o.jobs;
  spec.force = o.force;
  const auto parts = split(o.shard, '/');
  try {
    if (parts.size() != 2 || o.shard.find('/') != o.shard.rfind('/')) {
      throw std::invalid_argument("");
    }
    std::size_t used = 0;
    spec.shard_index = std::stoi(parts[0], &used);
    if (used != parts[0].size()) throw std::invalid_argument("");  // "1x/2"
    spec.shard_count = std::stoi(parts[1], &used);
    if (used != parts[1].size()) throw std::invalid_argument("");
  } catch (const std::exception&) {
    std::cerr << fmt::format("obsloc: --shard '{}': expected K/N, e.g. 2/4\n", o.shard);
    return 2;
  }
  if (spec.shard_count < 1 || spec.shard_index < 1 || spec.shard_index > spec.shard_count) {
    std::cerr << fmt::format("obsloc: --shard '{}': K must be in 1..N\n", o.shard);
    return 2;
  }
  std::vector<ConfigOverride> overrides;
  if (!o.scenario.empty()) overrides.push_back({"task.scenario", o.scenario, "--scenario"});
  append_swarm_overrides(o.swarm, overrides);
  const LoadedConfig config = load_config(o.config, overrides);

  const auto progress = campaign_progress_printer();
  const CampaignOutcome out = obsloc::run_campaign(config, spec, progress);
  std::cerr << fmt::format("campaign: {} trials run, {} already done, wall time {:.1f} s -> {}\n",
                           out.ran, out.skipped, out.wall_s, o.out);
  return 0;
}

int run_merge(const MergeOptions& o) {
  merge_campaigns(o.out, o.shards);
  std::cerr << fmt::format("merge: {} shards -> {}\n", o.shards.size(), o.out);
  return 0;
}

}  // namespace obsloc::tools
