// Reading and writing a swarm's flight CSV: the header's columns to robots and pairs, each
// row checked and turned into a SwarmFlightSample, and back.
#include "obsloc/io/swarm_flight_csv.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <istream>
#include <map>
#include <optional>
#include <ostream>
#include <tuple>

#include <fmt/format.h>

#include "csv_cells.hpp"
#include "obsloc/io/atomic_file.hpp"
#include "obsloc/model/swarm.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {
namespace {

constexpr std::size_t kMaxWarnings = 20;

// What a swarm column holds. The first eight are a robot's; kRange is a pair's.
enum class Quantity { kVx, kVy, kYawRate, kHeight, kX, kY, kYaw, kZ, kRange };
const char* const kRobotPrefix[] = {"vx", "vy", "r", "h", "x", "y", "yaw", "z"};
constexpr int kRobotQuantities = 8;
constexpr int kOdometryQuantities = 4;  // vx, vy, r, h

struct Column {
  Quantity q = Quantity::kVx;
  int a = 0;   // the robot, or the pair's lower robot
  int b = -1;  // the pair's upper robot (kRange only)
  auto key() const { return std::make_tuple(static_cast<int>(q), a, b); }
};

std::string column_name(Quantity q, int a, int b = -1) {
  if (q == Quantity::kRange) return fmt::format("range_{}_{}", a, b);
  return fmt::format("{}_{}", kRobotPrefix[static_cast<int>(q)], a);
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// A robot index as a column name writes it: one digit 0..7; -1 otherwise.
int robot_index(const std::string& s) {
  if (s.size() != 1 || s[0] < '0' || s[0] - '0' >= kMaxRobots) return -1;
  return s[0] - '0';
}

// A header name of the swarm's form: "<prefix>_<digits>" or "range_<digits>_<digits>"; the
// digits are returned unchecked. nullopt for any other name (a column the format ignores).
struct SwarmName {
  Quantity q = Quantity::kVx;
  std::string a, b;
};
std::optional<SwarmName> swarm_name(const std::string& name) {
  const std::string range = "range_";
  if (name.compare(0, range.size(), range) == 0) {
    const std::string rest = name.substr(range.size());
    const auto sep = rest.find('_');
    if (sep == std::string::npos) return std::nullopt;
    SwarmName n{Quantity::kRange, rest.substr(0, sep), rest.substr(sep + 1)};
    if (!all_digits(n.a) || !all_digits(n.b)) return std::nullopt;
    return n;
  }
  const auto sep = name.rfind('_');
  if (sep == std::string::npos || !all_digits(name.substr(sep + 1))) return std::nullopt;
  const std::string prefix = name.substr(0, sep);
  for (int q = 0; q < kRobotQuantities; ++q) {
    if (prefix == kRobotPrefix[q]) return SwarmName{static_cast<Quantity>(q), name.substr(sep + 1), ""};
  }
  return std::nullopt;
}

// The first line that is neither blank nor a comment; false at the end. Throws
// FlightLogError for a line longer than csv::kMaxLineBytes.
bool next_content_line(std::istream& in, std::string& line, long& line_no,
                       const std::string& source) {
  while (csv::read_line(in, line, line_no, source)) {
    const std::string stripped = csv::trim(line);
    if (!stripped.empty() && stripped[0] != '#') return true;
  }
  return false;
}

// The header: which field holds which column, and the robots and pairs it describes.
struct Header {
  std::size_t fields = 0;
  int t = -1;                             // field of t
  int robots = 0;                         // 1 + the highest k of vx_k
  std::vector<std::array<int, kRobotQuantities>> robot;  // [k][q]: field, -1 if absent
  std::vector<std::pair<RobotPair, int>> ranges;         // pair order, with the field
  bool truth = false;                     // x_k, y_k, yaw_k of every robot
  std::vector<std::string> names;         // by field, for messages
};

Header read_header(const std::vector<std::string>& fields, const std::string& source, long line_no,
                   const std::string& line, FlightLogStats& st) {
  Header h;
  h.fields = fields.size();
  for (const std::string& name : fields) h.names.push_back(csv::printable(name));
  auto error = [&](const std::string& what) {
    return FlightLogError(fmt::format("{}:{}: {}", source, line_no, what));
  };
  const std::vector<std::string>& pair_columns = flight_csv_columns();
  std::map<std::tuple<int, int, int>, std::size_t> seen;  // column -> field
  std::vector<std::pair<Column, std::size_t>> columns;
  for (std::size_t f = 0; f < fields.size(); ++f) {
    const std::string& name = fields[f];
    if (name.empty()) throw error(fmt::format("header field {} is empty", f + 1));
    if (name == "t") {
      if (h.t >= 0) throw error(fmt::format("column 't' appears twice (fields {} and {})", h.t + 1, f + 1));
      h.t = static_cast<int>(f);
      continue;
    }
    if (std::find(pair_columns.begin(), pair_columns.end(), name) != pair_columns.end()) {
      throw error(fmt::format("column '{}' (field {}) is the two-robot format's; a swarm CSV names "
                              "each robot's columns by its index (vx_0, vy_0, ..., range_0_1; "
                              "docs/flight-csv.md)", h.names[f], f + 1));
    }
    const std::optional<SwarmName> n = swarm_name(name);
    if (!n) {
      st.ignored_columns.push_back(h.names[f]);
      continue;
    }
    Column c;
    c.q = n->q;
    c.a = robot_index(n->a);
    if (c.a < 0) {
      throw error(fmt::format("column '{}' (field {}): robot index '{}' is not one of 0..{}", h.names[f],
                              f + 1, csv::printable(n->a, 20), kMaxRobots - 1));
    }
    if (c.q == Quantity::kRange) {
      c.b = robot_index(n->b);
      if (c.b < 0) {
        throw error(fmt::format("column '{}' (field {}): robot index '{}' is not one of 0..{}", h.names[f],
                                f + 1, csv::printable(n->b, 20), kMaxRobots - 1));
      }
      if (c.a == c.b) throw error(fmt::format("column '{}' (field {}): a range is between two robots", h.names[f], f + 1));
      if (c.a > c.b) {
        throw error(fmt::format("column '{}' (field {}): write the pair lower robot first, as '{}'", name,
                                f + 1, column_name(Quantity::kRange, c.b, c.a)));
      }
    }
    if (const auto it = seen.find(c.key()); it != seen.end()) {
      throw error(fmt::format("column '{}' appears twice (fields {} and {})", name, it->second + 1, f + 1));
    }
    seen[c.key()] = f;
    columns.emplace_back(c, f);
  }
  if (h.t < 0) throw error(fmt::format("required column 't' is missing (header: {})", csv::printable(csv::trim(line))));
  for (const auto& [c, f] : columns)
    if (c.q == Quantity::kVx) h.robots = std::max(h.robots, c.a + 1);
  if (h.robots == 0) throw error(fmt::format("no robot columns vx_0, vy_0, ... (header: {})", csv::printable(csv::trim(line))));
  h.robot.assign(static_cast<std::size_t>(h.robots), {});
  for (auto& r : h.robot) r.fill(-1);
  for (const auto& [c, f] : columns) {
    const int top = std::max(c.a, c.b);
    if (top >= h.robots) {
      throw error(fmt::format("column '{}' (field {}): robot {} has no column vx_{} (the robots are "
                              "0..{}, from the vx_k columns)", h.names[f], f + 1, top, top, h.robots - 1));
    }
    if (c.q == Quantity::kRange) {
      h.ranges.push_back({RobotPair{c.a, c.b}, static_cast<int>(f)});
    } else {
      h.robot[static_cast<std::size_t>(c.a)][static_cast<std::size_t>(c.q)] = static_cast<int>(f);
    }
  }
  for (int k = 0; k < h.robots; ++k) {
    for (const Quantity q : {Quantity::kVx, Quantity::kVy}) {
      if (h.robot[static_cast<std::size_t>(k)][static_cast<std::size_t>(q)] < 0) {
        throw error(fmt::format("required column '{}' is missing (robots 0..{}, from the vx_k columns; "
                                "header: {})", column_name(q, k), h.robots - 1,
                                csv::printable(csv::trim(line))));
      }
    }
  }
  if (h.robots < 3) {
    throw error("robots 0 and 1 only: a two-robot flight is written in the two-robot format "
                "(vix, ..., range; docs/flight-csv.md)");
  }
  if (h.ranges.empty()) {
    throw error(fmt::format("no range column (range_k_l for the pair k < l, e.g. range_0_1; header: {})",
                            csv::printable(csv::trim(line))));
  }
  std::sort(h.ranges.begin(), h.ranges.end(), [](const auto& x, const auto& y) {
    return std::make_pair(x.first.a, x.first.b) < std::make_pair(y.first.a, y.first.b);
  });
  int pose_columns = 0;
  for (const auto& r : h.robot)
    for (const Quantity q : {Quantity::kX, Quantity::kY, Quantity::kYaw}) pose_columns += r[static_cast<std::size_t>(q)] >= 0;
  h.truth = pose_columns > 0;
  for (int k = 0; k < h.robots; ++k) {
    const auto& r = h.robot[static_cast<std::size_t>(k)];
    for (const Quantity q : {Quantity::kX, Quantity::kY, Quantity::kYaw}) {
      if (h.truth && r[static_cast<std::size_t>(q)] < 0) {
        throw error(fmt::format("ground-truth column '{}' is missing (give x_k, y_k, yaw_k of every "
                                "robot 0..{} or none)", column_name(q, k), h.robots - 1));
      }
    }
    const int z = r[static_cast<std::size_t>(Quantity::kZ)];
    if (!h.truth && z >= 0) {
      throw error(fmt::format("column '{}' (field {}): a ground-truth height without the poses "
                              "(x_k, y_k, yaw_k)", h.names[static_cast<std::size_t>(z)], z + 1));
    }
  }
  return h;
}

}  // namespace

bool is_swarm_flight_csv(std::istream& in) {
  std::string line;
  try {
    long line_no = 0;
    if (!next_content_line(in, line, line_no, "")) return false;
  } catch (const FlightLogError&) {
    return false;  // not a CSV; the reader says why, naming the file
  }
  bool swarm = false;
  for (const std::string& name : csv::split_fields(line)) {
    if (name == "vix") return false;
    const std::optional<SwarmName> n = swarm_name(name);
    swarm = swarm || (n && n->q == Quantity::kVx);
  }
  return swarm;
}

bool is_swarm_flight_csv(const std::string& path) {
  std::ifstream in(path);
  return in && is_swarm_flight_csv(in);
}

SwarmFlightLog read_swarm_flight_csv(std::istream& in, const std::string& source,
                                     const CsvReadOptions& options) {
  if (options.columns) {
    throw FlightLogError(fmt::format("{}: a swarm CSV does not take a column map ({}) yet: the map "
                                     "is for the two-robot format's fields", source,
                                     options.columns->source));
  }
  SwarmFlightLog log;
  log.source = source;
  auto& st = log.stats;
  st.format = "csv";
  auto warn = [&](const std::string& msg) {
    if (st.warnings.size() < kMaxWarnings) st.warnings.push_back(msg);
  };

  std::string line;
  long line_no = 0;
  if (!next_content_line(in, line, line_no, source)) {
    if (in.bad()) throw FlightLogError(fmt::format("{}: read error", source));
    throw FlightLogError(fmt::format("{}: no header line (empty file?)", source));
  }
  const Header h = read_header(csv::split_fields(line), source, line_no, line, st);
  const int M = h.robots;
  log.robots = M;
  // Each robot's last value of each odometry column (0 before the first): an empty cell holds it.
  std::vector<std::array<double, kOdometryQuantities>> last(static_cast<std::size_t>(M));
  for (auto& l : last) l.fill(0.0);
  std::int64_t prev_utime = 0;
  long prev_line = 0;
  std::string prev_t;

  while (next_content_line(in, line, line_no, source)) {
    const std::vector<std::string> fields = csv::split_fields(line);
    ++st.lines;
    auto bad_row = [&](const std::string& reason, const std::string& msg) {
      if (!options.skip_invalid) throw FlightLogError(msg);
      ++st.skipped_rows[reason];
      warn(msg);
    };
    if (fields.size() != h.fields) {
      bad_row("wrong field count", fmt::format("{}:{}: {} fields, the header has {} (truncated or malformed line)",
                                               source, line_no, fields.size(), h.fields));
      continue;
    }
    auto cell_msg = [&](int f, const std::string& reason) {
      const auto field = static_cast<std::size_t>(f);
      return fmt::format("{}:{}: column '{}' (field {}): value '{}': {}", source, line_no, h.names[field],
                         f + 1, csv::printable(fields[field]), reason);
    };
    auto bad_cell = [&](int f, const std::string& reason) {
      const std::string msg = cell_msg(f, reason);
      if (!options.skip_invalid) throw FlightLogError(msg);
      ++st.skipped_values[reason];
      warn(msg);
    };
    // Field f's number: nullopt if absent (f < 0), empty or dropped. nan_is_missing: NaN means "none".
    auto number = [&](int f, bool nan_is_missing) -> std::optional<double> {
      if (f < 0) return std::nullopt;
      std::optional<double> v;
      try {
        v = csv::parse_number(fields[static_cast<std::size_t>(f)]);
      } catch (const std::invalid_argument&) {
        bad_cell(f, "not a number");
        return std::nullopt;
      }
      if (!v) return std::nullopt;
      if (std::isnan(*v)) {
        if (!nan_is_missing) bad_cell(f, "NaN is not allowed here (leave the cell empty for a missing value)");
        return std::nullopt;
      }
      if (std::isinf(*v)) {
        bad_cell(f, "infinite value");
        return std::nullopt;
      }
      return v;
    };

    const std::string& t_cell = fields[static_cast<std::size_t>(h.t)];
    const csv::TimeCell t = csv::read_time(t_cell);
    if (!t.problem.empty()) {
      bad_row(t.problem, cell_msg(h.t, t.problem));
      continue;
    }
    if (!log.samples.empty()) {
      const csv::TimeOrder order = csv::time_order(t.utime, prev_utime, prev_t, prev_line);
      if (!order.reason.empty()) {
        bad_row(order.reason, cell_msg(h.t, order.detail));
        continue;
      }
    }

    SwarmFlightSample s;
    s.utime = t.utime;
    s.odometry.resize(static_cast<std::size_t>(M));
    for (int k = 0; k < M; ++k) {
      const auto& cols = h.robot[static_cast<std::size_t>(k)];
      auto& held = last[static_cast<std::size_t>(k)];
      bool any = false;
      for (std::size_t q = 0; q < kOdometryQuantities; ++q) {
        const std::optional<double> v = number(cols[q], false);
        if (v) held[q] = *v;
        any = any || v.has_value();
      }
      if (any) s.odometry[static_cast<std::size_t>(k)] = OdometryRecord{t.utime, k, held[0], held[1], held[2], held[3]};
    }
    for (const auto& [pair, f] : h.ranges) {
      std::optional<double> r = number(f, true);
      if (r && *r < 0.0) {
        bad_cell(f, "negative range");
        r.reset();
      } else if (r && *r > kMaxRange) {
        bad_cell(f, "range above 100 km (impossible)");
        r.reset();
      }
      if (r) s.ranges.push_back(RangeRecord{t.utime, pair.a, pair.b, *r});
    }
    if (h.truth) {
      SwarmTruthRecord truth;
      truth.utime = t.utime;
      int present = 0;
      for (int k = 0; k < M; ++k) {
        const auto& cols = h.robot[static_cast<std::size_t>(k)];
        const std::optional<double> x = number(cols[static_cast<std::size_t>(Quantity::kX)], true);
        const std::optional<double> y = number(cols[static_cast<std::size_t>(Quantity::kY)], true);
        const std::optional<double> yaw = number(cols[static_cast<std::size_t>(Quantity::kYaw)], true);
        const std::optional<double> z = number(cols[static_cast<std::size_t>(Quantity::kZ)], true);
        present += x.has_value() + y.has_value() + yaw.has_value();
        truth.poses.push_back(Pose{x.value_or(0.0), y.value_or(0.0), yaw.value_or(0.0),
                                   z.value_or(last[static_cast<std::size_t>(k)][3])});
      }
      if (present == 3 * M) {
        for (int k = 1; k < M; ++k) truth.relative.push_back(relative_state(truth.poses[0], truth.poses[static_cast<std::size_t>(k)]));
        s.truth = truth;
      } else if (present > 0) {
        ++st.skipped_values["incomplete ground truth"];
        warn(fmt::format("{}:{}: ground truth incomplete ({} of {} pose values): row has no truth",
                         source, line_no, present, 3 * M));
      }
    }
    log.samples.push_back(std::move(s));
    prev_utime = t.utime;
    prev_line = line_no;
    prev_t = t_cell;
  }
  if (in.bad()) throw FlightLogError(fmt::format("{}: read error", source));
  if (log.samples.empty()) throw FlightLogError(fmt::format("{}: no data rows", source));
  return log;
}

SwarmFlightLog read_swarm_flight_csv(const std::string& path, const CsvReadOptions& options) {
  std::ifstream in(path);
  if (!in) throw FlightLogError(fmt::format("{}: cannot open", path));
  return read_swarm_flight_csv(in, path, options);
}

std::vector<std::string> swarm_flight_csv_columns(int robots, const std::vector<RobotPair>& pairs,
                                                  bool truth) {
  std::vector<std::string> cols{"t"};
  for (int k = 0; k < robots; ++k)
    for (int q = 0; q < kOdometryQuantities; ++q) cols.push_back(column_name(static_cast<Quantity>(q), k));
  for (const RobotPair& p : pairs) cols.push_back(column_name(Quantity::kRange, p.a, p.b));
  if (truth) {
    for (int k = 0; k < robots; ++k)
      for (int q = kOdometryQuantities; q < kRobotQuantities; ++q) cols.push_back(column_name(static_cast<Quantity>(q), k));
  }
  return cols;
}

void write_swarm_flight_csv(const SwarmFlightLog& log, std::ostream& out) {
  const int M = log.robots;
  if (M < 3 || M > kMaxRobots) {
    throw FlightLogError(fmt::format("{}: {} robots: the swarm CSV holds 3 to {} (two robots: the "
                                     "two-robot format)", log.source, M, kMaxRobots));
  }
  // The pairs that range, in pair order; a row holds one range of each.
  std::vector<RobotPair> pairs;
  for (const SwarmFlightSample& s : log.samples) {
    for (std::size_t n = 0; n < s.ranges.size(); ++n) {
      const RangeRecord& r = s.ranges[n];
      if (r.from_robot < 0 || r.to_robot >= M || r.from_robot >= r.to_robot) {
        throw FlightLogError(fmt::format("{}: a range between robots {} and {} at utime {}: not a pair "
                                         "of robots 0..{}", log.source, r.from_robot, r.to_robot, s.utime, M - 1));
      }
      for (std::size_t m = 0; m < n; ++m) {
        if (s.ranges[m].from_robot == r.from_robot && s.ranges[m].to_robot == r.to_robot) {
          throw FlightLogError(fmt::format("{}: two ranges between robots {} and {} at utime {}: a CSV row "
                                           "holds one per pair", log.source, r.from_robot, r.to_robot, s.utime));
        }
      }
      const RobotPair p{r.from_robot, r.to_robot};
      if (std::find(pairs.begin(), pairs.end(), p) == pairs.end()) pairs.push_back(p);
    }
  }
  if (pairs.empty()) pairs.push_back(RobotPair{0, 1});
  std::sort(pairs.begin(), pairs.end(), [](const RobotPair& x, const RobotPair& y) {
    return std::make_pair(x.a, x.b) < std::make_pair(y.a, y.b);
  });
  const bool truth = log.has_truth();

  out << "# obsloc swarm flight CSV (docs/flight-csv.md), " << M << " robots";
  if (!log.source.empty()) out << "; from " << log.source;
  out << "\n";
  const std::vector<std::string> cols = swarm_flight_csv_columns(M, pairs, truth);
  for (std::size_t c = 0; c < cols.size(); ++c) out << (c ? "," : "") << cols[c];
  out << "\n";
  for (const SwarmFlightSample& s : log.samples) {
    std::string row = csv::shortest(static_cast<double>(s.utime) / 1e6);
    for (int k = 0; k < M; ++k) {
      const auto k_index = static_cast<std::size_t>(k);
      if (k_index < s.odometry.size() && s.odometry[k_index]) {
        const OdometryRecord& o = *s.odometry[k_index];
        for (const double v : {o.vx, o.vy, o.yaw_rate, o.height}) row += "," + csv::shortest(v);
      } else {
        row += ",,,,";
      }
    }
    for (const RobotPair& p : pairs) {
      row += ",";
      for (const RangeRecord& r : s.ranges)
        if (r.from_robot == p.a && r.to_robot == p.b) row += csv::shortest(r.range);
    }
    if (truth) {
      if (s.truth && s.truth->poses.size() == static_cast<std::size_t>(M)) {
        for (const Pose& p : s.truth->poses)
          for (const double v : {p.x, p.y, p.yaw, p.height}) row += "," + csv::shortest(v);
      } else {
        for (int k = 0; k < M; ++k) row += ",,,,";
      }
    }
    out << row << "\n";
  }
}

void write_swarm_flight_csv(const SwarmFlightLog& log, const std::string& path) {
  // A log the format cannot hold throws from the writer: no file is left behind either.
  write_file_atomically(path, [&](std::ostream& out) { write_swarm_flight_csv(log, out); });
}

}  // namespace obsloc
