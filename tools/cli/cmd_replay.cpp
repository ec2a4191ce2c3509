// `obsloc replay FILE` and `obsloc export-csv LOG`, for a pair or a swarm (LCM log or flight CSV).
#include <filesystem>
#include <fstream>
#include <iostream>

#include "live_commands.hpp"
#include "live_util.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/io/column_map.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/estimates_csv.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/app/plausibility.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/io/swarm_flight_csv.hpp"
#include "obsloc/io/swarm_flight_log.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc::tools {
namespace {

// Via PATH.tmp, renamed into place: a failed or killed replay leaves no half file.
void write_json_file(const std::filesystem::path& path, const nlohmann::ordered_json& j) {
  write_file_atomically(path.string(), j.dump(2) + "\n");
}

// The plausibility warnings (docs/replay.md), each printed once and counted in replay.json.
void report_plausibility(const PlausibilityInput& in, double range_std, nlohmann::ordered_json& report) {
  const auto warnings = check_plausibility(in, range_std);
  for (const auto& w : warnings) log_line("obsloc replay: warning: " + w.message);
  report["plausibility"] = to_json(warnings);
}

long sum(const std::map<std::string, long>& m) {
  long n = 0;
  for (const auto& [k, v] : m) n += v;
  return n;
}

// The reader's first few messages (CSV skips; LCM damage and dropped events), then, for an
// LCM log, one line of totals when anything was dropped or damaged.
void print_read_warnings(const std::string& cmd, const std::string& source, const FlightLogStats& st) {
  const bool lcm = st.format == "lcm";
  for (const auto& w : st.warnings) log_line(cmd + (lcm ? ": warning: " : ": skipped: ") + w);
  if (!lcm) return;
  const long dropped = sum(st.malformed) + sum(st.invalid);
  std::int64_t bytes = 0;
  for (const auto& d : st.damage) bytes += d.skipped;
  if (dropped > 0 || !st.damage.empty()) {
    log_line(fmt::format("{}: warning: {}: {} undecodable and {} invalid messages dropped; {} "
                         "damaged stretches ({} bytes){}",
                         cmd, source, sum(st.malformed), sum(st.invalid), st.damage.size(), bytes,
                         st.truncated ? ", the log is truncated" : ""));
  }
}

void print_read_warnings(const std::string& cmd, const FlightLog& log) {
  print_read_warnings(cmd, log.source, log.stats);
}

// A swarm CSV holds no configuration, but its columns say how many robots flew: sim.robots is
// set to that unless the configuration (--config) sets it to another swarm size (run_swarm_replay
// then refuses the mismatch, naming both).
LoadedConfig swarm_csv_config(const SwarmFlightLog& log, const std::optional<std::string>& path,
                              std::string* source) {
  LoadedConfig cfg = replay_config(std::nullopt, log.source, path, source);
  if (cfg.config.sim.robots == log.robots || cfg.config.sim.robots != 2) return cfg;
  const std::string from = fmt::format("{} ({} robots)", log.source, log.robots);
  *source += "; sim.robots from " + from;
  return load_config(path, {ConfigOverride{"sim.robots", std::to_string(log.robots), from}});
}

// A swarm's recording (sim.robots > 2), an LCM log or a swarm CSV: the swarm estimator over it.
int run_swarm_replay_cmd(const ReplayCmdOptions& o, const SwarmFlightLog& log, const LoadedConfig& cfg,
                         const std::string& config_source) {
  namespace fs = std::filesystem;
  const fs::path dir = o.out.empty() ? fs::path("replay-" + fs::path(o.file).filename().string())
                                     : fs::path(o.out);
  fs::create_directories(dir);
  const std::string log_path = (dir / "replay.lcm").string();
  SwarmReplayOptions ro;
  ro.whatif_controller = o.whatif;
  ro.seed = o.seed;
  SwarmReplayOutput r = run_swarm_replay(log, cfg, log_path, ro);
  r.report["config"] = config_source;
  r.report["log"] = log_path;
  report_plausibility(plausibility_input(log), cfg.config.ekf.range_std, r.report);
  const std::string estimates_path = (dir / "estimates.csv").string();
  write_estimates_csv(estimates_path, r.rows, true, log.source);
  r.report["estimates_csv"] = estimates_path;
  if (r.result) {
    auto metrics = to_json(*r.result);
    metrics["recording"] = r.report["recording"];
    write_json_file(dir / "metrics.json", metrics);
    r.report["metrics"] = (dir / "metrics.json").string();
    std::cout << metrics.dump() << "\n";
  }
  write_json_file(dir / "replay.json", r.report);
  print_read_warnings("obsloc replay", log.source, log.stats);
  log_line(fmt::format("obsloc replay: swarm of {} robots, {} samples ({}), {} estimates -> {}", log.robots,
                       log.samples.size(), log.stats.format, r.estimates.size(), dir.string()));
  return 0;
}

int run_swarm_replay_cmd(const ReplayCmdOptions& o) {
  std::string config_source;
  if (is_lcm_log(o.file)) {
    const SwarmFlightLog log = read_swarm_lcm_log(o.file);
    const LoadedConfig cfg = replay_config(log.meta, log.source, o.config, &config_source);
    return run_swarm_replay_cmd(o, log, cfg, config_source);
  }
  CsvReadOptions csv;
  csv.skip_invalid = o.skip_invalid;
  const SwarmFlightLog log = read_swarm_flight_csv(o.file, csv);
  const LoadedConfig cfg = swarm_csv_config(log, o.config, &config_source);
  return run_swarm_replay_cmd(o, log, cfg, config_source);
}

}  // namespace

int run_replay(const ReplayCmdOptions& o) {
  CsvReadOptions csv;
  csv.skip_invalid = o.skip_invalid;
  if (!o.columns.empty()) {
    // A bad map is a configuration error (exit 2), as is a map for an input that takes none.
    csv.columns = read_column_map(o.columns);
    if (is_lcm_log(o.file)) {
      throw ConfigError(fmt::format("--columns {}: {} is an LCM log; a column map is for a CSV "
                                    "from another logger", o.columns, o.file));
    }
    if (is_swarm_flight_csv(o.file)) {
      throw ConfigError(fmt::format("--columns {}: {} is a swarm CSV; swarm CSVs do not take a "
                                    "column map yet (the map is for the two-robot format)",
                                    o.columns, o.file));
    }
  }
  if (is_lcm_log(o.file) ? is_swarm_lcm_log(o.file) : is_swarm_flight_csv(o.file)) {
    return run_swarm_replay_cmd(o);
  }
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
  FieldNames names;
  if (csv.columns) {
    r.report["input"]["column_map"] = csv.columns->to_json();
    names = [&map = *csv.columns](const std::string& field) { return map.column_name(field); };
  }
  report_plausibility(plausibility_input(log, names), cfg.config.ekf.range_std, r.report);
  const std::string estimates_path = (dir / "estimates.csv").string();
  write_estimates_csv(estimates_path, r.rows, false, log.source);
  r.report["estimates_csv"] = estimates_path;
  if (r.result) {
    auto metrics = to_json(*r.result);
    metrics["recording"] = to_json(r.recording);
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
  if (is_swarm_lcm_log(o.log)) {
    const SwarmFlightLog log = read_swarm_lcm_log(o.log);
    print_read_warnings("obsloc export-csv", log.source, log.stats);
    if (o.out.empty()) {
      write_swarm_flight_csv(log, std::cout);
      std::cout.flush();
    } else {
      write_swarm_flight_csv(log, o.out);
      log_line(fmt::format("obsloc export-csv: swarm of {} robots, {} rows to {}", log.robots,
                           log.samples.size(), o.out));
    }
    return 0;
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
