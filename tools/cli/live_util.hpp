// Small helpers shared by the live subcommands: configuration, signals, reports.
#pragma once

#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "live_commands.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc::tools {

// Set by SIGINT / SIGTERM.
inline volatile std::sig_atomic_t g_stop_requested = 0;

inline void on_stop_signal(int) { g_stop_requested = 1; }

// SIGINT and SIGTERM request a clean stop; SIGPIPE is ignored (a closed stdout pipe).
inline void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking poll returns so the loop sees the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

inline bool stop_requested() { return g_stop_requested != 0; }

inline LoadedConfig load_node_config(const CommonNodeOptions& o) {
  std::vector<ConfigOverride> overrides;
  if (!o.scenario.empty()) overrides.push_back({"task.scenario", o.scenario, "--scenario"});
  append_swarm_overrides(o.swarm, overrides);
  return load_config(o.config, overrides);
}


// One JSON line on stdout, written with a single write so that lines of several processes
// sharing a pipe do not interleave.
inline void print_json_line(const nlohmann::ordered_json& j) {
  const std::string line = j.dump() + "\n";
  std::fwrite(line.data(), 1, line.size(), stdout);
  std::fflush(stdout);
}

inline void log_line(const std::string& s) {
  const std::string line = s + "\n";
  std::fwrite(line.data(), 1, line.size(), stderr);
  std::fflush(stderr);
}

}  // namespace obsloc::tools
