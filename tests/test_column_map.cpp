// Column maps (docs/flight-csv.md, "Another logger's columns: a column map"): a recording with
// another logger's names, units and delimiter reads to the very samples (and replays to the
// very estimates) of the flight CSV it was rewritten from; every unit and delimiter; every
// error of a map names the map file, line, key and value; plausibility names the file's column.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "obsloc/app/plausibility.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/column_map.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_csv.hpp"
#include "obsloc/model/rng.hpp"

namespace obsloc {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string temp_path(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / "obsloc_test_column_map";
  fs::create_directories(dir);
  return (dir / name).string();
}

ColumnMap map_of(const std::string& yaml) { return parse_column_map(yaml, "map.yaml"); }

// The ConfigError message of parsing `yaml` as map.yaml ("" if it parses).
std::string map_error(const std::string& yaml) {
  try {
    map_of(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

FlightLog read_with(const std::string& csv, const std::optional<ColumnMap>& map,
                    const std::string& source = "rec.tsv") {
  std::istringstream in(csv);
  CsvReadOptions opt;
  opt.columns = map;
  return read_flight_csv(in, source, opt);
}

std::string read_error(const std::string& csv, const ColumnMap& map) {
  try {
    read_with(csv, map);
  } catch (const FlightLogError& e) {
    return e.what();
  }
  return "";
}

// The decimal text of v * 10^k as a logger writing in that unit would: the digits of v's
// shortest text with the decimal point moved (2.3105, 3 -> "2310.5"; 1e-05, 3 -> "0.01").
std::string times_pow10(double v, int k) {
  std::string s = fmt::format("{}", v);
  std::string sign;
  if (s[0] == '-') {
    sign = "-";
    s.erase(0, 1);
  }
  int exp10 = 0;
  if (const auto e = s.find('e'); e != std::string::npos) {
    exp10 = std::stoi(s.substr(e + 1));
    s.erase(e);
  }
  const auto dot = s.find('.');
  int point = static_cast<int>(dot == std::string::npos ? s.size() : dot);
  if (dot != std::string::npos) s.erase(dot, 1);
  point += exp10 + k;
  std::string out;
  if (point <= 0) out = "0." + std::string(static_cast<std::size_t>(-point), '0') + s;
  else if (point >= static_cast<int>(s.size())) out = s + std::string(static_cast<std::size_t>(point) - s.size(), '0');
  else out = s.substr(0, static_cast<std::size_t>(point)) + "." + s.substr(static_cast<std::size_t>(point));
  while (out.size() > 1 && out[0] == '0' && out[1] != '.') out.erase(0, 1);
  return sign + out;
}

// Radians as degrees with 21 significant digits (extended precision): what a logger in
// degrees writes, close enough that the reader's pi/180 gives back the very double.
std::string degrees(double rad) {
  const long double deg = static_cast<long double>(rad) * 180.0L / 3.141592653589793238462643383279502884L;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.21Lg", deg);
  return buf;
}

// The other logger's layout used throughout: tab-separated, its own names in its own order,
// ms, mm/s, deg/s, cm heights, mm ranges and positions, degrees; a column it has that the
// format does not (battery).
const char* kOtherLoggerMap = R"(# another logger's recording
delimiter: tab
columns:
  t:     {name: time_ms, unit: ms}
  vix:   {name: vel_x_a, unit: mm/s}
  viy:   {name: vel_y_a, unit: mm/s}
  ri:    {name: gyro_z_a, unit: deg/s}
  hi:    {name: alt_a, unit: cm}
  vjx:   {name: vel_x_b, unit: mm/s}
  vjy:   {name: vel_y_b, unit: mm/s}
  rj:    {name: gyro_z_b, unit: deg/s}
  hj:    {name: alt_b, unit: cm}
  range: {name: uwb_dist, unit: mm}
  xi:    {name: mocap_x_a, unit: mm}
  yi:    {name: mocap_y_a, unit: mm}
  yawi:  {name: yaw_a, unit: deg}
  xj:    {name: mocap_x_b, unit: mm}
  yj:    {name: mocap_y_b, unit: mm}
  yawj:  {name: yaw_b, unit: deg}
)";

std::string rewrite_for_other_logger(const FlightLog& log) {
  std::string out = "# rewritten from " + log.source + "\n";
  out += "uwb_dist\ttime_ms\tbattery\tvel_x_a\tvel_y_a\tgyro_z_a\talt_a\tvel_x_b\tvel_y_b\tgyro_z_b\t"
         "alt_b\tmocap_x_a\tmocap_y_a\tyaw_a\tmocap_x_b\tmocap_y_b\tyaw_b\n";
  auto cell = [](const std::optional<double>& v, int k) { return v ? times_pow10(*v, k) : ""; };
  auto deg_cell = [](const std::optional<double>& v) { return v ? degrees(*v) : ""; };
  for (const FlightSample& s : log.samples) {
    std::vector<std::string> c;
    c.push_back(cell(s.range, 3));
    c.push_back(times_pow10(static_cast<double>(s.utime) / 1e6, 3));
    c.push_back("11.9");
    for (int r = 0; r < 2; ++r) {
      c.push_back(cell(s.odometry[r].vx, 3));
      c.push_back(cell(s.odometry[r].vy, 3));
      c.push_back(deg_cell(s.odometry[r].yaw_rate));
      c.push_back(cell(s.odometry[r].height, 2));
    }
    const bool truth = s.truth && s.truth->has_poses;
    for (int r = 0; r < 2; ++r) {
      const Pose* p = truth ? (r == 0 ? &s.truth->pose_i : &s.truth->pose_j) : nullptr;
      c.push_back(p ? times_pow10(p->x, 3) : "");
      c.push_back(p ? times_pow10(p->y, 3) : "");
      c.push_back(p ? degrees(p->yaw) : "");
    }
    out += fmt::format("{}\n", fmt::join(c, "\t"));
  }
  return out;
}

void expect_same_samples(const FlightLog& a, const FlightLog& b) {
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t n = 0; n < a.samples.size(); ++n) {
    const FlightSample& x = a.samples[n];
    const FlightSample& y = b.samples[n];
    ASSERT_EQ(x.utime, y.utime) << n;
    for (int r = 0; r < 2; ++r) {  // optional<double> ==: bit for bit
      ASSERT_EQ(x.odometry[r].vx, y.odometry[r].vx) << n;
      ASSERT_EQ(x.odometry[r].vy, y.odometry[r].vy) << n;
      ASSERT_EQ(x.odometry[r].yaw_rate, y.odometry[r].yaw_rate) << n;
      ASSERT_EQ(x.odometry[r].height, y.odometry[r].height) << n;
    }
    ASSERT_EQ(x.range, y.range) << n;
    ASSERT_EQ(x.truth.has_value(), y.truth.has_value()) << n;
    if (x.truth) {
      for (const auto& [p, q] : {std::pair{&x.truth->pose_i, &y.truth->pose_i},
                                 std::pair{&x.truth->pose_j, &y.truth->pose_j}}) {
        ASSERT_EQ(p->x, q->x) << n;
        ASSERT_EQ(p->y, q->y) << n;
        ASSERT_EQ(p->yaw, q->yaw) << n;
        ASSERT_EQ(p->height, q->height) << n;
      }
      ASSERT_EQ(x.truth->relative, y.truth->relative) << n;
    }
  }
}

TEST(ColumnMap, ReadsNamesUnitsDelimiterAndTheShortForm) {
  const ColumnMap m = map_of("delimiter: whitespace\ncolumns:\n  range: {name: uwb_dist, unit: mm}\n"
                             "  vix: vel_x\n  ri: {unit: deg/s}\n");
  EXPECT_EQ(m.delimiter, CsvDelimiter::kWhitespace);
  ASSERT_EQ(m.columns.size(), 3u);
  EXPECT_EQ(m.column_name("range"), "uwb_dist");
  EXPECT_EQ(m.column_name("vix"), "vel_x");
  EXPECT_EQ(m.column_name("ri"), "ri");  // a unit only: its own name
  EXPECT_EQ(m.column_name("viy"), "viy");  // not mapped
  EXPECT_EQ(m.unit("range").decimal_exponent, -3);
  EXPECT_TRUE(m.unit("ri").degrees);
  EXPECT_TRUE(m.unit("vix").is_si());
  EXPECT_EQ(m.unit("vix").name, "m/s");
  EXPECT_EQ(m.find("range")->where, "map.yaml:3");
  EXPECT_EQ(m.to_json().dump(), R"({"file":"map.yaml","delimiter":"whitespace","columns":{"range":)"
                                R"({"name":"uwb_dist","unit":"mm"},"vix":{"name":"vel_x","unit":"m/s"},)"
                                R"("ri":{"name":"ri","unit":"deg/s"}}})");
  EXPECT_EQ(map_of("delimiter: comma\n").delimiter, CsvDelimiter::kComma);
  EXPECT_EQ(map_of("columns: {}\n").columns.size(), 0u);
  EXPECT_EQ(units_of_field("range"), (std::vector<std::string>{"m", "cm", "mm"}));
}

TEST(ColumnMap, EveryUnitConvertsToSi) {
  const std::string header = "time\tvx_a\tvy_a\tr_a\th_a\tvx_b\tvy_b\tr_b\th_b\tdist\n";
  auto read_one = [&](const std::string& units, const std::string& row) {
    return read_with(header + row + "\n", map_of(units)).samples.at(0);
  };
  auto map_text = [&](const std::string& t, const std::string& v, const std::string& r,
                      const std::string& l) {
    return fmt::format(
        "delimiter: tab\ncolumns:\n  t: {{name: time, unit: {0}}}\n  vix: {{name: vx_a, unit: {1}}}\n"
        "  viy: {{name: vy_a, unit: {1}}}\n  ri: {{name: r_a, unit: {2}}}\n  hi: {{name: h_a, unit: {3}}}\n"
        "  vjx: {{name: vx_b, unit: {1}}}\n  vjy: {{name: vy_b, unit: {1}}}\n  rj: {{name: r_b, unit: {2}}}\n"
        "  hj: {{name: h_b, unit: {3}}}\n  range: {{name: dist, unit: {3}}}\n", t, v, r, l);
  };
  const FlightSample si = read_one(map_text("s", "m/s", "rad/s", "m"),
                                   "1.234567\t1.5\t-0.25\t1.5707963267948966\t1.2\t0.5\t0\t3.141592653589793\t0.05\t2.3105");
  EXPECT_EQ(si.utime, 1234567);
  EXPECT_EQ(*si.range, 2.3105);
  const FlightSample milli = read_one(map_text("ms", "mm/s", "deg/s", "mm"),
                                      "1234.567\t1500\t-250\t90\t1200\t500\t0\t180\t50\t2310.5");
  const FlightSample micro = read_one(map_text("us", "cm/s", "deg/s", "cm"),
                                      "1234567\t150\t-25\t90\t120\t50\t0\t180\t5\t231.05");
  const FlightSample nano = read_one(map_text("ns", "mm/s", "rad/s", "mm"),
                                     "1234567000\t1.5e3\t-2.5E2\t1.5707963267948966\t+1.2e3\t5e2\t-0\t3.141592653589793\t5e1\t2.3105e3");
  for (const FlightSample* s : {&milli, &micro, &nano}) {
    EXPECT_EQ(s->utime, si.utime);
    for (int r = 0; r < 2; ++r) {
      EXPECT_EQ(s->odometry[r].vx, si.odometry[r].vx);
      EXPECT_EQ(s->odometry[r].vy, si.odometry[r].vy);
      EXPECT_EQ(s->odometry[r].yaw_rate, si.odometry[r].yaw_rate) << r;  // 90 deg/s: pi/2, bit for bit
      EXPECT_EQ(s->odometry[r].height, si.odometry[r].height);
    }
    EXPECT_EQ(s->range, si.range);
  }
  // A time in ms below a microsecond rounds as the same time in seconds does.
  EXPECT_EQ(read_one(map_text("ms", "m/s", "rad/s", "m"), "0.0004\t0\t0\t0\t0\t0\t0\t0\t0\t1").utime, 0);
  EXPECT_EQ(read_one(map_text("ms", "m/s", "rad/s", "m"), "0.0006\t0\t0\t0\t0\t0\t0\t0\t0\t1").utime, 1);
  EXPECT_EQ(read_one(map_text("ns", "m/s", "rad/s", "m"), "1500\t0\t0\t0\t0\t0\t0\t0\t0\t1").utime, 2);
  // The range's bounds apply in metres: 100 km is 1e8 mm.
  EXPECT_EQ(*read_one(map_text("s", "m/s", "rad/s", "mm"), "0\t0\t0\t0\t0\t0\t0\t0\t0\t1e8").range, 1e5);
  EXPECT_THAT(read_error(header + "0\t0\t0\t0\t0\t0\t0\t0\t0\t100000001\n", map_of(map_text("s", "m/s", "rad/s", "mm"))),
              HasSubstr("rec.tsv:2: column 'dist' (field 10): value '100000001': range above 100 km"));
}

// Exact: the power of ten is applied to the decimal text, so "X" mm is the double "Xe-3" m
// is; X * 1e-3 in doubles is not (this test finds such values and fails on that reader).
TEST(ColumnMap, PowersOfTenAreExactAndDegreesGiveBackTheirRadians) {
  Rng rng(3);
  const ColumnMap map = map_of("columns:\n  range: {unit: mm}\n  ri: {unit: deg/s}\n  vix: {unit: cm/s}\n");
  std::string csv = "t,vix,viy,ri,vjx,vjy,range\n";
  std::vector<double> ranges, rates, speeds;
  int naive_differs = 0;
  for (int k = 0; k < 2000; ++k) {
    const double d = rng.uniform(0, 50) * std::pow(10.0, rng.uniform(-6, 3));
    const double w = rng.normal(2.0);
    const double v = rng.normal(3.0);
    ranges.push_back(d);
    rates.push_back(w);
    speeds.push_back(v);
    const std::string mm = times_pow10(d, 3);
    naive_differs += std::stod(mm) * 1e-3 != d;
    csv += fmt::format("{},{},0,{},0,0,{}\n", k, times_pow10(v, 2), degrees(w), mm);
  }
  EXPECT_GT(naive_differs, 0);  // the naive conversion would not give these back
  const FlightLog log = read_with(csv, map, "rec.csv");
  ASSERT_EQ(log.samples.size(), ranges.size());
  for (std::size_t k = 0; k < ranges.size(); ++k) {
    ASSERT_EQ(*log.samples[k].range, ranges[k]) << k;
    ASSERT_EQ(*log.samples[k].odometry[0].yaw_rate, rates[k]) << k;
    ASSERT_EQ(*log.samples[k].odometry[0].vx, speeds[k]) << k;
  }
}

TEST(ColumnMap, EveryDelimiterReadsTheSameSamples) {
  const std::string rows[] = {"t,vix,viy,vjx,vjy,range", "0,,,,,", "0.01,0.5,-0.25,1,2,", "0.02,0.5,-0.25,1,2,3.5"};
  auto join = [&](const std::string& sep, bool whitespace) {
    std::string out = "# header comment\n";
    for (const std::string& r : rows) {
      std::string line;
      std::stringstream ss(r);
      std::string cell;
      std::vector<std::string> cells;
      while (std::getline(ss, cell, ',')) cells.push_back(cell);
      if (r.back() == ',') cells.emplace_back();
      for (std::size_t c = 0; c < cells.size(); ++c) {
        std::string v = cells[c];
        if (whitespace && v.empty()) v = "nan";  // no empty cell: nan is no range
        line += (c ? sep : "") + v;
      }
      out += line + "\r\n";
    }
    return out;
  };
  const std::string comma = join(",", false);
  const FlightLog ref = read_with(comma, std::nullopt, "rec.csv");
  EXPECT_EQ(ref.samples.size(), 3u);
  expect_same_samples(read_with(join(",", false), map_of("delimiter: comma\n")), ref);
  expect_same_samples(read_with(join(";", false), map_of("delimiter: semicolon\n")), ref);
  expect_same_samples(read_with(join("\t", false), map_of("delimiter: tab\n")), ref);
  // Whitespace: runs of blanks, leading and trailing ones ignored; nan for the missing range.
  // The first row's velocities cannot be empty there: drop that row from both.
  const std::string ws = "  t   vix\tviy vjx  vjy range  \n0.01 0.5 -0.25\t\t1 2 nan\n 0.02 0.5 -0.25 1 2 3.5\n";
  const FlightLog from_ws = read_with(ws, map_of("delimiter: whitespace\n"));
  const FlightLog ref2 = read_with("t,vix,viy,vjx,vjy,range\n0.01,0.5,-0.25,1,2,\n0.02,0.5,-0.25,1,2,3.5\n",
                                   std::nullopt);
  expect_same_samples(from_ws, ref2);
  // There nan in a velocity is an error that says why an empty cell is no way out.
  EXPECT_THAT(read_error("t vix viy vjx vjy range\n0 nan 0 0 0 1\n", map_of("delimiter: whitespace\n")),
              HasSubstr("rec.tsv:2: column 'vix' (field 2): value 'nan': NaN is not allowed here (a "
                        "whitespace-delimited file has no empty cell"));
  // A comma file read as tab-separated is one column: the map's delimiter is the one used.
  EXPECT_THAT(read_error(comma, map_of("delimiter: tab\n")), HasSubstr("required column 't' is missing"));
}

TEST(ColumnMap, ARewrittenRecordingReadsToBitIdenticalSamples) {
  Rng rng(11);
  FlightLog log;
  log.source = "generated";
  std::int64_t utime = 1'234'567;
  for (int k = 0; k < 500; ++k) {
    FlightSample s;
    utime += 1 + static_cast<std::int64_t>(rng.uniform(0, 50000));
    s.utime = utime;
    for (int r = 0; r < 2; ++r) {
      if (k > 0) {
        s.odometry[r].vx = rng.uniform(-2, 2) * std::pow(10.0, rng.uniform(-9, 1));
        s.odometry[r].vy = rng.normal(1.0);
        if (k % 7 != 3) s.odometry[r].yaw_rate = rng.normal(0.3);
        s.odometry[r].height = 1.0 + rng.uniform(0, 1e-3);
      }
    }
    if (k % 5 != 0) s.range = rng.uniform(0, 10);
    if (k % 4 != 1) {
      TruthSample t;
      t.has_poses = true;
      t.pose_i = Pose{rng.normal(3), rng.normal(3), rng.uniform(-30, 30), s.odometry[0].height.value_or(0)};
      t.pose_j = Pose{rng.normal(3), rng.normal(3), rng.uniform(-30, 30), s.odometry[1].height.value_or(0)};
      t.relative = relative_state(t.pose_i, t.pose_j);
      s.truth = t;
    }
    log.samples.push_back(s);
  }
  std::ostringstream csv;
  write_flight_csv(log, csv);
  const FlightLog original = read_with(csv.str(), std::nullopt, "original.csv");
  const FlightLog other = read_with(rewrite_for_other_logger(log), map_of(kOtherLoggerMap));
  expect_same_samples(other, original);
  EXPECT_EQ(other.stats.ignored_columns, std::vector<std::string>{"battery"});
}

TEST(ColumnMap, ARewrittenSimulationReplaysToTheSameEstimates) {
  const LoadedConfig cfg = load_config_text(
      "trial:\n  duration: 12.0\nsim:\n  range_period_steps: 25\nfaults:\n  dropout_burst_rate: 0.1\n"
      "  yaw_rate_scale_i: 1.3\n  range_outage: [5.0, 7.0]\n", "test");
  TrialSpec spec;
  spec.controller = "random";
  spec.seed = 2;
  spec.log_path = temp_path("sim.lcm");
  run_trial(cfg, spec);
  const FlightLog sim = read_lcm_flight_log(spec.log_path);
  std::ostringstream csv;
  write_flight_csv(sim, csv);
  const FlightLog original = read_with(csv.str(), std::nullopt, "sim.csv");
  const FlightLog other = read_with(rewrite_for_other_logger(original), map_of(kOtherLoggerMap));
  expect_same_samples(other, original);
  const ReplayOutput a = run_replay(original, cfg, ReplayOptions{});
  const ReplayOutput b = run_replay(other, cfg, ReplayOptions{});
  ASSERT_EQ(a.estimates.size(), b.estimates.size());
  ASSERT_EQ(a.estimates.size(), 1201u);
  for (std::size_t k = 0; k < a.estimates.size(); ++k) {
    ASSERT_EQ(a.estimates[k].utime, b.estimates[k].utime);
    ASSERT_EQ(a.estimates[k].x, b.estimates[k].x) << k;  // bit for bit
    ASSERT_EQ(a.estimates[k].P, b.estimates[k].P) << k;
  }
  ASSERT_TRUE(a.result && b.result);
  EXPECT_EQ(to_json(*a.result)["rmse_last5"], to_json(*b.result)["rmse_last5"]);
}

TEST(ColumnMap, EveryMapErrorNamesTheFileLineKeyAndValue) {
  // Unknown field, with the known ones.
  EXPECT_THAT(map_error("columns:\n  rnage: {name: uwb}\n"),
              HasSubstr("map.yaml:2: unknown key 'columns.rnage' (known here: t, vix, viy, ri, hi,"));
  EXPECT_THAT(map_error("delimter: tab\n"), HasSubstr("map.yaml:1: unknown key 'delimter' (known here: delimiter, columns)"));
  EXPECT_THAT(map_error("columns:\n  range: {name: uwb, units: mm}\n"),
              HasSubstr("map.yaml:2: unknown key 'columns.range.units' (known here: name, unit)"));
  // Unknown unit; a unit of another quantity.
  EXPECT_EQ(map_error("columns:\n  range: {name: uwb_dist, unit: furlong}\n"),
            "map.yaml:2: key 'columns.range.unit': value 'furlong' is not a unit obsloc knows for "
            "'range' (a length: m, cm, mm)");
  EXPECT_EQ(map_error("columns:\n  vix: {name: v}\n\n  range:\n    name: uwb_dist\n    unit: deg\n"),
            "map.yaml:6: key 'columns.range.unit': value 'deg' is not a unit of 'range' (a length: m, cm, mm)");
  EXPECT_THAT(map_error("columns:\n  t: {unit: mm}\n"),
              HasSubstr("map.yaml:2: key 'columns.t.unit': value 'mm' is not a unit of 't' (a time: s, ms, us, ns)"));
  EXPECT_THAT(map_error("columns:\n  ri: {unit: deg}\n"), HasSubstr("'columns.ri.unit': value 'deg' is not a unit of 'ri' (a yaw rate: rad/s, deg/s)"));
  EXPECT_THAT(map_error("columns:\n  yawj: {unit: [deg]}\n"), HasSubstr("map.yaml:2: key 'columns.yawj.unit': value '[deg]'"));
  // Unknown delimiter.
  EXPECT_EQ(map_error("# a map\ndelimiter: pipe\n"),
            "map.yaml:2: key 'delimiter': value 'pipe' is not one of: comma, semicolon, tab, whitespace");
  // Two fields on one column: both mapped, or onto an unmapped field's own name.
  EXPECT_EQ(map_error("columns:\n  vix: {name: vel}\n  viy: {name: vel}\n"),
            "map.yaml:3: key 'columns.viy': value 'vel' is also the column of field 'vix' (mapped at "
            "map.yaml:2): two fields cannot read one column");
  EXPECT_THAT(map_error("columns:\n  range: {name: vix}\n"),
              HasSubstr("map.yaml:2: key 'columns.range': value 'vix' is also the column of field 'vix' "
                        "(not mapped, it keeps its own name; map it to another name)"));
  EXPECT_EQ(map_error("columns:\n  range: {name: vix}\n  vix: {name: vx}\n"), "");  // a swap is fine
  // Names that are not texts, empty, padded, or hold the delimiter.
  EXPECT_EQ(map_error("columns:\n  range: {name: [a, b]}\n"),
            "map.yaml:2: key 'columns.range.name': value '[a, b]' is not a column name (a text)");
  EXPECT_THAT(map_error("columns:\n  range: {name: {a: 1}}\n"), HasSubstr("value '{a: 1}' is not a column name"));
  EXPECT_THAT(map_error("columns:\n  range:\n    name:\n"), HasSubstr("map.yaml:3: key 'columns.range.name': value 'null' is not a column name"));
  EXPECT_THAT(map_error("columns:\n  range: ~\n"), HasSubstr("map.yaml:2: key 'columns.range': expected a column name or {name: ..., unit: ...}, got null"));
  EXPECT_THAT(map_error("columns:\n  range: ''\n"), HasSubstr("map.yaml:2: key 'columns.range': the column name is empty"));
  EXPECT_THAT(map_error("columns:\n  range: ' uwb'\n"), HasSubstr("value ' uwb': a column name has no surrounding blanks"));
  EXPECT_THAT(map_error("columns:\n  range: 'uwb,dist'\n"), HasSubstr("value 'uwb,dist' holds the delimiter (comma)"));
  EXPECT_THAT(map_error("delimiter: whitespace\ncolumns:\n  range: uwb dist\n"),
              HasSubstr("map.yaml:3: key 'columns.range': value 'uwb dist' holds the delimiter (whitespace)"));
  EXPECT_THAT(map_error("columns:\n  range: {}\n"), HasSubstr("key 'columns.range': give name:, unit: or both"));
  // Keys twice, non-name keys, wrong shapes, empty and non-YAML files.
  EXPECT_THAT(map_error("columns:\n  range: a\n  range: b\n"), HasSubstr("map.yaml:3: key 'columns.range' is given twice (first at map.yaml:2)"));
  EXPECT_THAT(map_error("columns:\n  [a]: b\n"), HasSubstr("map.yaml:2: a key must be a name, got [a]"));
  EXPECT_THAT(map_error("columns: [t, vix]\n"), HasSubstr("map.yaml:1: key 'columns': expected a mapping of flight-CSV fields"));
  EXPECT_THAT(map_error("- t\n"), HasSubstr("map.yaml:1: expected a mapping (delimiter:, columns:), got [t]"));
  EXPECT_EQ(map_error(" \n"), "map.yaml: the column map is empty");
  EXPECT_EQ(map_error("# nothing\n"), "map.yaml: the column map holds no settings (only comments?)");
  EXPECT_THAT(map_error("columns:\n  range: {name: a\n"), HasSubstr("map.yaml:3: not valid YAML:"));
  // The file itself.
  try {
    read_column_map(temp_path("no-such-map.yaml"));
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no-such-map.yaml: cannot open the column map"));
  }
  const std::string big = temp_path("big.yaml");
  std::ofstream(big) << std::string((1 << 20) + 10, '#');
  try {
    read_column_map(big);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("big.yaml: more than 1048576 bytes: not a column map"));
  }
}

TEST(ColumnMap, AFileThatDoesNotMatchItsMapNamesBothAndTheFilesOwnColumns) {
  const ColumnMap map = map_of(kOtherLoggerMap);
  // A mapped column missing from the header: the CSV's line, the map's line, the field.
  EXPECT_THAT(read_error("time_ms\tvel_x_a\tvel_y_a\tgyro_z_a\talt_a\tvel_x_b\tvel_y_b\tgyro_z_b\talt_b\tuwb\n0\t\t\t\t\t\t\t\t\t\n", map),
              HasSubstr("rec.tsv:1: column 'uwb_dist' is missing: the column map map.yaml:13 names it "
                        "for field 'range' (header: time_ms\\tvel_x_a\\tvel_y_a\\t"));
  // An optional field the map names is required of the file too.
  const ColumnMap yaw_rate = map_of("columns:\n  ri: {name: gyro_z_a, unit: deg/s}\n");
  EXPECT_EQ(read_error("t,vix,viy,vjx,vjy,range\n0,,,,,\n", yaw_rate),
            "rec.tsv:1: column 'gyro_z_a' is missing: the column map map.yaml:2 names it for field "
            "'ri' (header: t,vix,viy,vjx,vjy,range)");
  // A required field the map leaves alone.
  EXPECT_EQ(read_error("t,vix,viy,gyro_z_a,vjx,vjy\n0,,,,,\n", yaw_rate),
            "rec.tsv:1: required column 'range' is missing (header: t,vix,viy,gyro_z_a,vjx,vjy); the column "
            "map map.yaml does not name it");
  // Cell errors name the file's column, the field number and the value as written.
  const std::string header = "uwb_dist\ttime_ms\tvel_x_a\tvel_y_a\tvel_x_b\tvel_y_b\n";
  const ColumnMap some = map_of("delimiter: tab\ncolumns:\n  t: {name: time_ms, unit: ms}\n  range: {name: uwb_dist, unit: mm}\n"
                                "  vix: vel_x_a\n  viy: vel_y_a\n  vjx: vel_x_b\n  vjy: vel_y_b\n");
  EXPECT_EQ(read_error(header + "-1500\t0\t\t\t\t\n", some),
            "rec.tsv:2: column 'uwb_dist' (field 1): value '-1500': negative range");
  EXPECT_EQ(read_error(header + "\t10\t\t\t\t\n\t10\t\t\t\t\n", some),
            "rec.tsv:3: column 'time_ms' (field 2): value '10': non-monotonic time: not after 10 (line 2)");
  EXPECT_EQ(read_error(header + "\t0.0004\t\t\t\t\n\t0.0001\t\t\t\t\n", some),
            "rec.tsv:3: column 'time_ms' (field 2): value '0.0001': non-monotonic time: not after 0.0004 (line 2)");
  EXPECT_EQ(read_error(header + "\t0\tfast\t\t\t\n", some),
            "rec.tsv:2: column 'vel_x_a' (field 3): value 'fast': not a number");
  EXPECT_EQ(read_error(header + "\t0\t\t\t\t\t\n", some), "rec.tsv:2: 7 fields, the header has 6 (truncated or malformed line)");
  // Some truth columns only: the file's names of all six.
  const ColumnMap truth = map_of("columns:\n  xi: {name: mx_a, unit: mm}\n  yawj: {name: yaw_b, unit: deg}\n");
  EXPECT_EQ(read_error("t,vix,viy,vjx,vjy,range,mx_a,yaw_b\n0,,,,,,,\n", truth),
            "rec.tsv:1: ground-truth column 'yi' is missing (give all of mx_a, yi, yawi, xj, yj, yaw_b or none)");
  // Renamed fields free their own names: a column 'vix' is then an unknown column.
  const FlightLog log = read_with("t,vix,viy,vjx,vjy,range,v\n0,9,,,,,1\n0.1,9,,,,,1\n",
                                  map_of("columns:\n  vix: v\n"));
  EXPECT_EQ(log.stats.ignored_columns, std::vector<std::string>{"vix"});
  EXPECT_EQ(*log.samples[1].odometry[0].vx, 1.0);
}

TEST(ColumnMap, TheSwarmAndLcmReadersRefuseAMap) {
  CsvReadOptions opt;
  opt.columns = map_of("columns:\n  range: uwb\n");
  std::istringstream swarm("t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1\n0,,,,,,,\n");
  try {
    read_swarm_flight_csv(swarm, "s.csv", opt);
    FAIL();
  } catch (const FlightLogError& e) {
    EXPECT_THAT(e.what(), HasSubstr("s.csv: a swarm CSV does not take a column map (map.yaml) yet"));
  }
  const LoadedConfig cfg = load_config_text("trial:\n  duration: 0.5\n", "test");
  TrialSpec spec;
  spec.controller = "random";
  spec.log_path = temp_path("refuse.lcm");
  run_trial(cfg, spec);
  try {
    read_flight_log(spec.log_path, opt);
    FAIL();
  } catch (const FlightLogError& e) {
    EXPECT_THAT(e.what(), HasSubstr("refuse.lcm: an LCM log does not take a column map (map.yaml)"));
  }
}

TEST(ColumnMap, PlausibilityWarningsNameTheFilesOwnColumns) {
  // Ranges still in millimetres although the map says metres, yaw rates in degrees: the
  // warnings name uwb_dist and gyro_z_b, the columns the user knows.
  const ColumnMap map = map_of("delimiter: tab\ncolumns:\n  range: {name: uwb_dist, unit: m}\n  rj: gyro_z_b\n");
  std::string csv = "t\tvix\tviy\tvjx\tvjy\tgyro_z_b\tuwb_dist\n";
  for (int k = 0; k < 400; ++k) {
    csv += fmt::format("{}\t0.1\t0\t0.1\t0\t{}\t{}\n", k * 0.01, 30.0 + (k % 5), 2310.0 + k);
  }
  const FlightLog log = read_with(csv, map);
  const auto warnings = check_plausibility(
      plausibility_input(log, [&](const std::string& f) { return map.column_name(f); }), 0.1);
  std::vector<std::string> columns;
  for (const auto& w : warnings) columns.push_back(w.column);
  EXPECT_THAT(columns, ::testing::Contains("uwb_dist"));
  EXPECT_THAT(columns, ::testing::Contains("gyro_z_b"));
  EXPECT_THAT(columns, ::testing::Not(::testing::Contains("range")));
  bool named = false;
  for (const auto& w : warnings) {
    named = named || w.message.rfind("column 'uwb_dist': median 2510 (> 100 m)", 0) == 0;
  }
  EXPECT_TRUE(named);
}

}  // namespace
}  // namespace obsloc
