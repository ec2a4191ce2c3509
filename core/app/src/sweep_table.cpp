// sweep.csv: the headline metrics of each campaign of a sweep, one row per cell and seed.
#include "obsloc/app/sweep_table.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "obsloc/app/campaign.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/sim/metrics.hpp"

namespace obsloc {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double number_or_nan(const ojson& v) { return v.is_number() ? v.get<double>() : kNaN; }

// A trial's slowest-axis convergence time; a never-converged axis counts as the duration.
double slowest_axis_time(const ojson& r, double duration) {
  if (r.contains("robots")) {  // a swarm trial: its slowest follower
    const ojson& t = r["t_conv_slowest"];
    return r.value("converged", false) && t.is_number() ? t.get<double>() : duration;
  }
  double slowest = 0.0;
  for (const char* a : {"x", "y", "psi"}) {
    const ojson& t = r["t_conv"][a];
    slowest = std::max(slowest, t.is_number() ? t.get<double>() : duration);
  }
  return slowest;
}

const ojson& rmse_of(const ojson& r) { return r.contains("robots") ? r["rmse_pooled"] : r["rmse_last5"]; }

ojson finite_or_null(double v) { return std::isfinite(v) ? ojson(v) : ojson(); }

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

std::string csv_cell(const ojson& v) {
  if (v.is_null()) return "";
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// A cell of sweep.csv as written: quoted when it holds a comma, a quote or a line break.
std::string csv_text(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

const std::vector<std::string>& headline_columns() {
  static const std::vector<std::string> columns{
      "trials",        "converged",         "t_slow_mean",      "t_slow_median",
      "t_slow_max",    "rmse_pos_pooled",   "rmse_pos_median",  "rmse_psi_pooled",
      "solver_failures", "solve_ms_median", "wall_s"};
  return columns;
}

const std::vector<std::string>& headline_timing_columns() {
  static const std::vector<std::string> columns{"solve_ms_median", "wall_s"};
  return columns;
}

ojson headline_metrics(const std::vector<const ojson*>& results, double trial_duration) {
  ojson h;
  const std::size_t n = results.size();
  std::vector<double> slow, pos, solve;
  int converged = 0, failures = 0;
  bool any_failure_count = false;
  double sq_pos = 0.0, sq_psi = 0.0, wall = 0.0;
  for (const ojson* r : results) {
    converged += r->value("converged", false) ? 1 : 0;
    slow.push_back(slowest_axis_time(*r, trial_duration));
    const ojson& rm = rmse_of(*r);
    const double x = number_or_nan(rm["x"]), y = number_or_nan(rm["y"]), psi = number_or_nan(rm["psi"]);
    sq_pos += x * x + y * y;
    sq_psi += psi * psi;
    pos.push_back(std::hypot(x, y));
    if (r->contains("solver_failures")) {
      any_failure_count = true;
      failures += (*r)["solver_failures"].get<int>();
    }
    if (r->contains("solve_ms") && (*r)["solve_ms"]["median"].is_number()) {
      solve.push_back((*r)["solve_ms"]["median"].get<double>());
    }
    wall += number_or_nan(r->value("wall_s", ojson()));
  }
  const bool empty = n == 0;
  h["trials"] = n;
  h["converged"] = converged;
  h["t_slow_mean"] = empty ? ojson() : ojson(mean(slow));
  h["t_slow_median"] = empty ? ojson() : ojson(percentile(slow, 0.5));
  h["t_slow_max"] = empty ? ojson() : ojson(*std::max_element(slow.begin(), slow.end()));
  h["rmse_pos_pooled"] = empty ? ojson() : finite_or_null(std::sqrt(sq_pos / static_cast<double>(n)));
  h["rmse_pos_median"] = empty ? ojson() : finite_or_null(percentile(pos, 0.5));
  h["rmse_psi_pooled"] = empty ? ojson() : finite_or_null(std::sqrt(sq_psi / static_cast<double>(n)));
  h["solver_failures"] = any_failure_count ? ojson(failures) : ojson();
  h["solve_ms_median"] = solve.empty() ? ojson() : ojson(percentile(solve, 0.5));
  h["wall_s"] = empty ? ojson() : finite_or_null(wall);
  return h;
}

void write_sweep_table(const std::string& sweep_dir, const SweepPlan& plan) {
  const auto& d = plan.definition;
  std::vector<std::string> header{"cell"};
  for (const auto& s : d.sets) header.push_back(s.key);
  header.emplace_back("seed");
  for (const auto& c : d.controllers) {
    for (const auto& col : headline_columns()) header.push_back(c + "_" + col);
  }
  std::string csv;
  auto line = [&csv](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size(); ++i) csv += (i ? "," : "") + csv_text(cells[i]);
    csv += "\n";
  };
  line(header);
  for (std::size_t cell = 0; cell < plan.cells.size(); ++cell) {
    const double duration = plan.configs[cell].config.trial.duration;
    for (const std::uint64_t seed : d.seeds) {
      std::vector<std::string> row{plan.cells[cell].name};
      for (const auto& v : plan.cells[cell].values) row.push_back(v);
      row.push_back(std::to_string(seed));
      const std::string dir = plan.campaign_dir(sweep_dir, cell, seed);
      std::vector<ojson> results;
      if (fs::exists(fs::path(dir) / "results")) results = read_campaign_results(dir);
      std::map<std::string, std::vector<const ojson*>> by_controller;
      for (const auto& r : results) by_controller[r.value("controller", std::string())].push_back(&r);
      for (const auto& c : d.controllers) {
        const ojson h = headline_metrics(by_controller[c], duration);
        for (const auto& col : headline_columns()) row.push_back(csv_cell(h[col]));
      }
      line(row);
    }
  }
  write_file_atomically((fs::path(sweep_dir) / "sweep.csv").string(), csv);
}

}  // namespace obsloc
