// The `obsloc campaign` and `obsloc merge` subcommands: options and progress output.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "obsloc/app/campaign.hpp"
#include "swarm_options.hpp"

namespace obsloc::tools {

struct CampaignOptions {
  std::string out;
  std::string controllers = "nmpc,random";
  int trials = 30;
  std::uint64_t seed = 1;
  int jobs = 0;
  std::string shard = "1/1";
  std::string scenario;
  SwarmOptions swarm;
  std::optional<std::string> config;
  bool force = false;
};

struct MergeOptions {
  std::string out;
  std::vector<std::string> shards;
};

void add_campaign_options(CLI::App& cmd, CampaignOptions& o);
void add_merge_options(CLI::App& cmd, MergeOptions& o);
int run_campaign(const CampaignOptions& o);
int run_merge(const MergeOptions& o);

// A campaign's (and a sweep's) progress on stderr: on a terminal one line rewritten in place,
// else a line per finished trial naming it.
std::function<void(const CampaignProgress&)> campaign_progress_printer();

}  // namespace obsloc::tools
