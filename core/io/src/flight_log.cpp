// Reading recorded flights (LCM event logs, flight CSVs) and writing flight CSVs.
#include "obsloc/io/flight_log.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>

#include <fmt/format.h>

#include "csv_cells.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "stray_times.hpp"
#include "obsloc/io/event_log.hpp"
#include "lcm_messages.hpp"
#include "obsloc/io/channels.hpp"

namespace obsloc {
namespace {

constexpr std::size_t kMaxWarnings = 20;

// --- CSV columns ---------------------------------------------------------------------------
enum class Col {
  kT, kVix, kViy, kRi, kHi, kVjx, kVjy, kRj, kHj, kRange, kXi, kYi, kYawi, kXj, kYj, kYawj, kCount
};
const char* const kColNames[] = {"t",   "vix",   "viy", "ri", "hi",   "vjx", "vjy", "rj",
                                 "hj",  "range", "xi",  "yi", "yawi", "xj",  "yj",  "yawj"};
constexpr int kNumCols = static_cast<int>(Col::kCount);
bool is_required(Col c) {
  return c == Col::kT || c == Col::kVix || c == Col::kViy || c == Col::kVjx || c == Col::kVjy ||
         c == Col::kRange;
}

using csv::parse_number;
using csv::split_fields;
using csv::trim;
std::string fmt_double(double v) { return csv::shortest(v); }

}  // namespace

nlohmann::ordered_json FlightLogStats::to_json() const {
  nlohmann::ordered_json j;
  j["format"] = format;
  j[format == "csv" ? "data_lines" : "events"] = lines;
  j["skipped_rows"] = skipped_rows;
  j["skipped_values"] = skipped_values;
  j["malformed"] = malformed;
  j["invalid"] = invalid;
  j["duplicates"] = duplicates;
  j["other_channels"] = other_channels;
  j["ignored_columns"] = ignored_columns;
  j["truncated"] = truncated;
  if (format == "lcm") {
    nlohmann::ordered_json d = nlohmann::ordered_json::array();
    for (const auto& x : damage) {
      d.push_back({{"offset", x.offset}, {"events_before", x.events_before},
                   {"skipped_bytes", x.skipped}, {"at_end", x.at_end}, {"what", x.what}});
    }
    j["damage"] = d;
  }
  return j;
}

bool FlightLog::has_truth() const {
  return std::any_of(samples.begin(), samples.end(),
                     [](const FlightSample& s) { return s.truth.has_value(); });
}

const std::vector<std::string>& flight_csv_columns() {
  static const std::vector<std::string> cols(std::begin(kColNames), std::end(kColNames));
  return cols;
}

bool is_lcm_log(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(65536, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const std::string sync = "\xED\xA1\xDA\x01";
  if (head.compare(0, 4, sync) == 0) return true;
  // A damaged first event: binary bytes (a NUL: no CSV has one), then a sync word.
  const auto at = head.find(sync);
  return at != std::string::npos && head.find('\0') != std::string::npos;
}

// --- LCM event logs ------------------------------------------------------------------------

FlightLog read_lcm_flight_log(const std::string& path) {
  FlightLog log;
  log.source = path;
  log.stats.format = "lcm";
  auto warn = [&](const std::string& msg) {
    if (log.stats.warnings.size() < kMaxWarnings) log.stats.warnings.push_back(msg);
  };
  std::unique_ptr<EventLogReader> reader;
  try {
    reader = std::make_unique<EventLogReader>(path);
  } catch (const std::runtime_error& e) {
    throw FlightLogError(e.what());
  }
  std::map<std::int64_t, FlightSample> samples;
  auto sample_at = [&](std::int64_t utime) -> FlightSample& {
    FlightSample& s = samples[utime];
    s.utime = utime;
    return s;
  };
  auto& st = log.stats;
  EventLogEvent event;
  const EventLogEvent* ev = &event;
  StrayTimeFilter stray;
  // Damage (a cut or corrupt stretch) is reported where it is met, in file order.
  std::size_t damage_seen = 0;
  auto note_damage = [&] {
    for (; damage_seen < reader->damage().size(); ++damage_seen) {
      const EventLogDamage& d = reader->damage()[damage_seen];
      st.damage.push_back({d.offset, d.events_before, d.skipped, d.at_end, d.what});
      warn(d.describe(path));
    }
  };
  while (reader->next(event)) {
    note_damage();
    ++st.lines;
    const std::string& ch = ev->channel;
    const std::size_t size = ev->data.size();
    auto event_msg = [&](const std::string& problem) {
      return fmt::format("{}: event {} (byte {}) on {}: {}; skipped", path, ev->index, ev->offset,
                         ch, problem);
    };
    // Decodes into m; counts malformed / invalid; true if usable.
    auto take = [&](auto& m) {
      if (!decode_message(ev->data.data(), size, m)) {
        ++st.malformed[ch];
        warn(event_msg("does not decode as " + std::string(std::decay_t<decltype(m)>::getTypeName())));
        return false;
      }
      if (const std::string why = invalid_reason(m); !why.empty()) {
        ++st.invalid[ch];
        warn(event_msg(why));
        return false;
      }
      return true;
    };
    // A time-stamped message waits in the filter until the events after it show whether its
    // time fits the recording's clock (stray_times.hpp).
    auto timed = [&](std::int64_t utime, StrayTimeFilter::Apply apply) {
      stray.push(utime, std::move(apply),
                 [&st, &warn, &path, ch, index = ev->index, offset = ev->offset, utime](std::int64_t clock) {
                   ++st.invalid[ch];
                   warn(stray_time_message(path, index, offset, ch, utime, clock));
                 });
    };
    if (ch == channel::kOdometryI || ch == channel::kOdometryJ) {
      odometry_t m;
      if (!take(m)) continue;
      const int robot = ch == channel::kOdometryI ? 0 : 1;
      if (m.robot != robot) {
        ++st.invalid[ch];
        warn(event_msg(fmt::format("robot {} on the channel of robot {}", int{m.robot}, robot)));
        continue;
      }
      timed(m.utime, [&, ch, m, robot] {
        OdometryReading& o = sample_at(m.utime).odometry[robot];
        if (o.any()) ++st.duplicates[ch];
        o.vx = m.vx;
        o.vy = m.vy;
        o.yaw_rate = m.yaw_rate;
        o.height = m.height;
      });
    } else if (ch == channel::kRange) {
      range_t m;
      if (!take(m)) continue;
      if (!((m.from_robot == 0 && m.to_robot == 1) || (m.from_robot == 1 && m.to_robot == 0))) {
        ++st.invalid[ch];  // a swarm's range: this reader is the pair's
        warn(event_msg("range not between robots 0 and 1"));
        continue;
      }
      timed(m.utime, [&, ch, m] {
        FlightSample& s = sample_at(m.utime);
        if (s.range) ++st.duplicates[ch];
        s.range = m.range;
      });
    } else if (ch == channel::kGroundTruth) {
      ground_truth_t m;
      if (!take(m)) continue;
      timed(m.utime, [&, ch, m] {
        FlightSample& s = sample_at(m.utime);
        if (s.truth) ++st.duplicates[ch];
        TruthSample t;
        t.relative = State(m.x, m.y, m.psi);
        t.has_poses = true;
        t.pose_i = Pose{m.pose_i[0], m.pose_i[1], m.pose_i[2], m.pose_i[3]};
        t.pose_j = Pose{m.pose_j[0], m.pose_j[1], m.pose_j[2], m.pose_j[3]};
        s.truth = t;
      });
    } else if (ch == channel::kTrialMeta) {
      trial_meta_t m;
      if (!take(m)) continue;
      if (!log.meta) log.meta = to_record(m);
    } else if (ch == channel::kVelocityCommand) {
      velocity_command_t m;
      if (take(m)) timed(m.utime, [&log, r = to_record(m)] { log.commands.push_back(r); });
    } else if (ch == channel::kControllerStatus) {
      controller_status_t m;
      if (take(m)) timed(m.utime, [&log, r = to_record(m)] { log.statuses.push_back(r); });
    } else if (ch == channel::kFormationReference) {
      formation_reference_t m;
      if (take(m)) timed(m.utime, [&log, r = to_record(m)] { log.references.push_back(r); });
    } else if (ch == channel::kRelativeEstimate) {
      relative_estimate_t m;
      if (take(m)) timed(m.utime, [&log, r = to_record(m)] { log.estimates.push_back(r); });
    } else {
      ++st.other_channels[ch];
    }
  }
  stray.finish();
  note_damage();
  st.truncated = reader->truncated();
  bool any_odometry = false;
  log.samples.reserve(samples.size());
  for (auto& [utime, s] : samples) {
    any_odometry = any_odometry || s.odometry[0].any() || s.odometry[1].any();
    log.samples.push_back(std::move(s));
  }
  if (!any_odometry) {
    std::string damage;
    if (!st.damage.empty()) damage = "; " + reader->damage().front().describe(path);
    throw FlightLogError(fmt::format("{}: no usable ODOMETRY_I / ODOMETRY_J messages in {} whole "
                                     "events of {} bytes{}", path, st.lines, reader->file_size(),
                                     damage));
  }
  auto by_time = [](const auto& a, const auto& b) { return a.utime < b.utime; };
  std::stable_sort(log.commands.begin(), log.commands.end(), by_time);
  std::stable_sort(log.statuses.begin(), log.statuses.end(), by_time);
  std::stable_sort(log.references.begin(), log.references.end(), by_time);
  std::stable_sort(log.estimates.begin(), log.estimates.end(), by_time);
  return log;
}

// --- Flight CSV ----------------------------------------------------------------------------

FlightLog read_flight_csv(std::istream& in, const std::string& source,
                          const CsvReadOptions& options) {
  FlightLog log;
  log.source = source;
  log.stats.format = "csv";
  auto& st = log.stats;
  auto warn = [&](const std::string& msg) {
    if (st.warnings.size() < kMaxWarnings) st.warnings.push_back(msg);
  };

  std::string line;
  long line_no = 0;
  int index[kNumCols];  // field index of each known column, -1 if absent
  std::fill(std::begin(index), std::end(index), -1);
  std::size_t n_fields = 0;
  bool have_header = false;
  bool have_truth_cols = false;
  std::int64_t prev_utime = 0;
  long prev_line = 0;
  std::string prev_t;
  // The file's name and unit of each field: the column map's, else the format's own.
  const ColumnMap* map = options.columns ? &*options.columns : nullptr;
  const CsvDelimiter delimiter = map ? map->delimiter : CsvDelimiter::kComma;
  std::string names[kNumCols];
  ColumnUnit units[kNumCols];
  for (int c = 0; c < kNumCols; ++c) {
    names[c] = map ? map->column_name(kColNames[c]) : std::string(kColNames[c]);
    if (map) units[c] = map->unit(kColNames[c]);
  }

  while (csv::read_line(in, line, line_no, source)) {
    const std::string stripped = trim(line);
    if (stripped.empty() || stripped[0] == '#') continue;
    const std::vector<std::string> fields = split_fields(line, delimiter);

    if (!have_header) {
      have_header = true;
      n_fields = fields.size();
      for (std::size_t f = 0; f < fields.size(); ++f) {
        const std::string& name = fields[f];
        if (name.empty()) {
          throw FlightLogError(fmt::format("{}:{}: header field {} is empty", source, line_no, f + 1));
        }
        const auto* it = std::find(std::begin(names), std::end(names), name);
        if (it == std::end(names)) {
          st.ignored_columns.push_back(csv::printable(name));
          continue;
        }
        const auto c = static_cast<std::size_t>(it - std::begin(names));
        if (index[c] >= 0) {
          throw FlightLogError(fmt::format("{}:{}: column '{}' appears twice (fields {} and {})",
                                           source, line_no, name, index[c] + 1, f + 1));
        }
        index[c] = static_cast<int>(f);
      }
      for (int c = 0; c < kNumCols; ++c) {
        if (index[c] >= 0) continue;
        // A column the map names must be there (optional or not): a typo in the map is not
        // silently a missing yaw rate.
        if (const MappedColumn* m = map ? map->find(kColNames[c]) : nullptr) {
          throw FlightLogError(fmt::format(
              "{}:{}: column '{}' is missing: the column map {} names it for field '{}' (header: {})",
              source, line_no, csv::printable(m->name), m->where, kColNames[c],
              csv::printable(stripped)));
        }
        if (is_required(static_cast<Col>(c))) {
          throw FlightLogError(fmt::format(
              "{}:{}: required column '{}' is missing (header: {}){}", source, line_no, kColNames[c],
              csv::printable(stripped),
              map ? fmt::format("; the column map {} does not name it", map->source) : ""));
        }
      }
      int truth_cols = 0;
      for (int c = static_cast<int>(Col::kXi); c < kNumCols; ++c) truth_cols += index[c] >= 0;
      if (truth_cols != 0 && truth_cols != 6) {
        std::vector<std::string> all;
        for (int c = static_cast<int>(Col::kXi); c < kNumCols; ++c) all.push_back(names[c]);
        for (int c = static_cast<int>(Col::kXi); c < kNumCols; ++c) {
          if (index[c] < 0) {
            throw FlightLogError(fmt::format(
                "{}:{}: ground-truth column '{}' is missing (give all of {} or none)", source,
                line_no, csv::printable(names[c]), csv::printable(fmt::format("{}", fmt::join(all, ", ")))));
          }
        }
      }
      have_truth_cols = truth_cols == 6;
      continue;
    }

    ++st.lines;
    // A row problem: an error, or (lenient) the row is skipped and counted.
    auto bad_row = [&](const std::string& reason, const std::string& msg) {
      if (!options.skip_invalid) throw FlightLogError(msg);
      ++st.skipped_rows[reason];
      warn(msg);
    };
    if (fields.size() != n_fields) {
      bad_row("wrong field count",
              fmt::format("{}:{}: {} fields, the header has {} (truncated or malformed line)",
                          source, line_no, fields.size(), n_fields));
      continue;
    }
    auto cell_msg = [&](int c, const std::string& reason) {
      return fmt::format("{}:{}: column '{}' (field {}): value '{}': {}", source, line_no,
                         csv::printable(names[c]), index[c] + 1,
                         csv::printable(fields[static_cast<std::size_t>(index[c])]), reason);
    };
    // A cell problem: an error, or (lenient) the cell counts as missing.
    auto bad_cell = [&](int c, const std::string& reason) {
      const std::string msg = cell_msg(c, reason);
      if (!options.skip_invalid) throw FlightLogError(msg);
      ++st.skipped_values[reason];
      warn(msg);
    };
    // Parses column c: nullopt if absent, empty, or dropped. nan_is_missing: NaN means "none".
    auto number = [&](Col col, bool nan_is_missing) -> std::optional<double> {
      const int c = static_cast<int>(col);
      if (index[c] < 0) return std::nullopt;
      std::optional<double> v;
      try {
        v = parse_number(fields[static_cast<std::size_t>(index[c])], units[c]);
      } catch (const std::invalid_argument&) {
        bad_cell(c, "not a number");
        return std::nullopt;
      }
      if (!v) return std::nullopt;
      if (std::isnan(*v)) {
        if (nan_is_missing) return std::nullopt;
        bad_cell(c, delimiter == CsvDelimiter::kWhitespace
                        ? "NaN is not allowed here (a whitespace-delimited file has no empty cell "
                          "for a missing value: use delimiter tab or comma)"
                        : "NaN is not allowed here (leave the cell empty for a missing value)");
        return std::nullopt;
      }
      if (std::isinf(*v)) {
        bad_cell(c, "infinite value");
        return std::nullopt;
      }
      return v;
    };

    // Time: required, finite, strictly increasing (after rounding to microseconds).
    const int tc = static_cast<int>(Col::kT);
    const std::string& t_cell = fields[static_cast<std::size_t>(index[tc])];
    const csv::TimeCell t = csv::read_time(t_cell, units[tc]);
    if (!t.problem.empty()) {
      bad_row(t.problem, cell_msg(tc, t.problem));
      continue;
    }
    const std::int64_t utime = t.utime;
    if (!log.samples.empty()) {
      const csv::TimeOrder order = csv::time_order(utime, prev_utime, prev_t, prev_line);
      if (!order.reason.empty()) {
        bad_row(order.reason, cell_msg(tc, order.detail));
        continue;
      }
    }

    FlightSample s;
    s.utime = utime;
    const Col odo_cols[2][4] = {{Col::kVix, Col::kViy, Col::kRi, Col::kHi},
                                {Col::kVjx, Col::kVjy, Col::kRj, Col::kHj}};
    for (int r = 0; r < 2; ++r) {
      s.odometry[r].vx = number(odo_cols[r][0], false);
      s.odometry[r].vy = number(odo_cols[r][1], false);
      s.odometry[r].yaw_rate = number(odo_cols[r][2], false);
      s.odometry[r].height = number(odo_cols[r][3], false);
    }
    s.range = number(Col::kRange, true);
    if (s.range && *s.range < 0.0) {
      bad_cell(static_cast<int>(Col::kRange), "negative range");
      s.range.reset();
    } else if (s.range && *s.range > kMaxRange) {
      bad_cell(static_cast<int>(Col::kRange), "range above 100 km (impossible)");
      s.range.reset();
    }
    if (have_truth_cols) {
      std::optional<double> v[6];
      int present = 0;
      for (int k = 0; k < 6; ++k) {
        v[k] = number(static_cast<Col>(static_cast<int>(Col::kXi) + k), true);
        present += v[k].has_value();
      }
      if (present == 6) {
        TruthSample truth;
        truth.has_poses = true;
        truth.pose_i = Pose{*v[0], *v[1], *v[2], s.odometry[0].height.value_or(0.0)};
        truth.pose_j = Pose{*v[3], *v[4], *v[5], s.odometry[1].height.value_or(0.0)};
        truth.relative = relative_state(truth.pose_i, truth.pose_j);
        s.truth = truth;
      } else if (present > 0) {
        ++st.skipped_values["incomplete ground truth"];
        warn(fmt::format("{}:{}: ground truth incomplete ({} of 6 values): row has no truth",
                         source, line_no, present));
      }
    }
    log.samples.push_back(s);
    prev_utime = utime;
    prev_line = line_no;
    prev_t = t_cell;
  }
  if (in.bad()) throw FlightLogError(fmt::format("{}: read error", source));
  if (!have_header) {
    throw FlightLogError(line_no == 0
        ? fmt::format("{}: empty file (neither an LCM log nor a flight CSV)", source)
        : fmt::format("{}: no header line ({} lines, all blank or comments)", source, line_no));
  }
  if (log.samples.empty()) throw FlightLogError(fmt::format("{}: no data rows", source));
  return log;
}

FlightLog read_flight_csv(const std::string& path, const CsvReadOptions& options) {
  std::ifstream in(path);
  if (!in) throw FlightLogError(fmt::format("{}: cannot open", path));
  return read_flight_csv(in, path, options);
}

namespace {

// A file named as LCM logs are (.lcm, .lcmlog, lcm-logger's lcmlog-DATE.NN) that is not one is
// refused as such, instead of being read as a flight CSV and failing on its first line.
void refuse_a_damaged_lcm_log_by_name(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const std::string ext = p.extension().string();
  const bool named = ext == ".lcm" || ext == ".lcmlog" || p.filename().string().rfind("lcmlog-", 0) == 0;
  if (!named) return;
  std::error_code ec;
  const auto size = fs::file_size(p, ec);
  throw FlightLogError(fmt::format(
      "{}: not an LCM event log: {} (named like one, so not read as a flight CSV)", path,
      !ec && size == 0 ? "the file is empty" : "no event sync word 0xEDA1DA01 in its first 64 KiB"));
}

}  // namespace

FlightLog read_flight_log(const std::string& path, const CsvReadOptions& options) {
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw FlightLogError(fmt::format("{}: cannot open", path));
  }
  if (!is_lcm_log(path)) {
    refuse_a_damaged_lcm_log_by_name(path);
    return read_flight_csv(path, options);
  }
  if (options.columns) {
    throw FlightLogError(fmt::format("{}: an LCM log does not take a column map ({}): the map is "
                                     "for a CSV's columns", path, options.columns->source));
  }
  return read_lcm_flight_log(path);
}

void write_flight_csv(const FlightLog& log, std::ostream& out) {
  const bool truth = std::any_of(log.samples.begin(), log.samples.end(), [](const FlightSample& s) {
    return s.truth && s.truth->has_poses;
  });
  out << "# obsloc flight CSV (docs/flight-csv.md)";
  if (!log.source.empty()) out << "; from " << log.source;
  out << "\n";
  const int n_cols = truth ? kNumCols : static_cast<int>(Col::kXi);
  for (int c = 0; c < n_cols; ++c) out << (c ? "," : "") << kColNames[c];
  out << "\n";
  auto opt = [](const std::optional<double>& v) { return v ? fmt_double(*v) : std::string(); };
  for (const FlightSample& s : log.samples) {
    std::string row = fmt_double(static_cast<double>(s.utime) / 1e6);
    for (int r = 0; r < 2; ++r) {
      const OdometryReading& o = s.odometry[r];
      row += "," + opt(o.vx) + "," + opt(o.vy) + "," + opt(o.yaw_rate) + "," + opt(o.height);
    }
    row += "," + opt(s.range);
    if (truth) {
      if (s.truth && s.truth->has_poses) {
        const Pose& a = s.truth->pose_i;
        const Pose& b = s.truth->pose_j;
        for (double v : {a.x, a.y, a.yaw, b.x, b.y, b.yaw}) row += "," + fmt_double(v);
      } else {
        row += ",,,,,,";
      }
    }
    out << row << "\n";
  }
}

void write_flight_csv(const FlightLog& log, const std::string& path) {
  write_file_atomically(path, [&](std::ostream& out) { write_flight_csv(log, out); });
}

}  // namespace obsloc
