// `obsloc replay FILE` and `obsloc export-csv LOG`.
#include <filesystem>
#include <fstream>
#include <iostream>

#include "live_commands.hpp"
#include "live_util.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/io/swarm_flight_log.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc::tools {
namespace {

void write_json_file(const std::filesystem::path& path, const nlohmann::ordered_json& j) {
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(fmt::format("{}: write failed", path.string()));
}

long sum(const std::map<std::string, long>& m) {
  long n = 0;
  for (const auto& [k, v] : m) n += v;
  return n;
}

// The reader's first few messages (CSV skips; LCM damage and dropped events), then, for an
// LCM log, one line of totals when anything was dropped or damaged.
void print_read_warnings(const std::string& cmd, const FlightLog& log) {
  const bool lcm = log.stats.format == "lcm";
  for (const auto& w : log.stats.warnings) log_line(cmd + (lcm ? ": warning: " : ": skipped: ") + w);
  if (!lcm) return;
  const long dropped = sum(log.stats.malformed) + sum(log.stats.invalid);
  std::int64_t bytes = 0;
  for (const auto& d : log.stats.damage) bytes += d.skipped;
  if (dropped > 0 || !log.stats.damage.empty()) {
    log_line(fmt::format("{}: warning: {}: {} undecodable and {} invalid messages dropped; {} "
                         "damaged stretches ({} bytes){}",
                         cmd, log.source, sum(log.stats.malformed), sum(log.stats.invalid),
                         log.stats.damage.size(), bytes,
                         log.stats.truncated ? ", the log is truncated" : ""));
  }
}

}  // namespace

// A swarm's LCM log (sim.robots > 2): the swarm estimator over it.
int run_swarm_replay_cmd(const ReplayCmdOptions& o) {
  const SwarmFlightLog log = read_swarm_lcm_log(o.file);
  std::string config_source;
  const LoadedConfig cfg = replay_config(log.meta, log.source, o.config, &config_source);
  if (!o.whatif.empty()) {
    throw std::invalid_argument("--controller-what-if: no controller plans a swarm yet");
  }
  namespace fs = std::filesystem;
  const fs::path dir = o.out.empty() ? fs::path("replay-" + fs::path(o.file).filename().string())
                                     : fs::path(o.out);
  fs::create_directories(dir);
  const std::string log_path = (dir / "replay.lcm").string();
  SwarmReplayOutput r = run_swarm_replay(log, cfg, log_path);
  r.report["config"] = config_source;
  r.report["log"] = log_path;
  if (r.result) {
    const auto metrics = to_json(*r.result);
    write_json_file(dir / "metrics.json", metrics);
    r.report["metrics"] = (dir / "metrics.json").string();
    std::cout << metrics.dump() << "\n";
  }
  write_json_file(dir / "replay.json", r.report);
  for (const auto& w : log.stats.warnings) log_line("obsloc replay: warning: " + w);
  log_line(fmt::format("obsloc replay: swarm of {} robots, {} samples, {} estimates -> {}", log.robots,
                       log.samples.size(), r.estimates.size(), dir.string()));
  return 0;
}

int run_replay(const ReplayCmdOptions& o) {
  if (is_lcm_log(o.file) && is_swarm_lcm_log(o.file)) return run_swarm_replay_cmd(o);
  CsvReadOptions csv;
  csv.skip_invalid = o.skip_invalid;
  const FlightLog log = read_flight_log(o.file, csv);
  std::string config_source;
  const LoadedConfig cfg = replay_config(log, o.config, &config_source);

  namespace fs = std::filesystem;
  const fs::path dir = o.out.empty() ? fs::path("replay-" + fs::path(o.file).filename().string())
                                     : fs::path(o.out);
  fs::create_directories(dir);
  ReplayOptions ro;
  ro.log_path = (dir / "replay.lcm").string();
  ro.whatif_controller = o.whatif;
  ro.seed = o.seed;
  ReplayOutput r = run_replay(log, cfg, ro);

  r.report["config"] = config_source;
  r.report["log"] = ro.log_path;
  if (r.result) {
    const auto metrics = to_json(*r.result);
    write_json_file(dir / "metrics.json", metrics);
    r.report["metrics"] = (dir / "metrics.json").string();
    std::cout << metrics.dump() << "\n";
  }
  write_json_file(dir / "replay.json", r.report);

  print_read_warnings("obsloc replay", log);
  const long skipped_rows = sum(log.stats.skipped_rows), skipped_values = sum(log.stats.skipped_values);
  const long dropped = sum(log.stats.malformed) + sum(log.stats.invalid);
  log_line(fmt::format(
      "obsloc replay: {} samples ({}), {} estimates, {} ranges; skipped {} rows and {} values, "
      "dropped {} messages; config: {}; wrote {}{}",
      log.samples.size(), log.stats.format, r.estimates.size(),
      r.report["estimator"]["ranges_used"].get<long>(), skipped_rows, skipped_values, dropped,
      config_source, ro.log_path, r.result ? "" : " (no ground truth: no metrics)"));
  return 0;
}

int run_export_csv(const ExportCmdOptions& o) {
  if (!is_lcm_log(o.log)) {
    throw FlightLogError(fmt::format("{}: not an LCM event log", o.log));
  }
  const FlightLog log = read_lcm_flight_log(o.log);
  print_read_warnings("obsloc export-csv", log);
  if (o.out.empty()) {
    write_flight_csv(log, std::cout);
    std::cout.flush();
  } else {
    write_flight_csv(log, o.out);
    log_line(fmt::format("obsloc export-csv: {} rows to {}", log.samples.size(), o.out));
  }
  return 0;
}

}  // namespace obsloc::tools
