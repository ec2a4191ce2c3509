// Flight CSV reading and writing (docs/flight-csv.md): exact round trip, missing values,
// irregular times, and the documented error / skip for every kind of bad input.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <sys/resource.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "obsloc/io/config.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/model/rng.hpp"

namespace obsloc {
using ::testing::HasSubstr;

namespace {

const char* kHeader = "t,vix,viy,ri,hi,vjx,vjy,rj,hj,range\n";

FlightLog parse(const std::string& text, bool skip_invalid = false) {
  std::istringstream in(text);
  CsvReadOptions opt;
  opt.skip_invalid = skip_invalid;
  return read_flight_csv(in, "flight.csv", opt);
}

// The error message of parsing `text` strictly ("" if it parses).
std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const FlightLogError& e) {
    return e.what();
  }
  return "";
}

long count(const std::map<std::string, long>& m, const std::string& key) {
  const auto it = m.find(key);
  return it == m.end() ? 0 : it->second;
}

TEST(FlightCsv, RoundTripIsExact) {
  Rng rng(11);
  FlightLog log;
  log.source = "generated";
  std::int64_t utime = 1'234'567;
  for (int k = 0; k < 300; ++k) {
    FlightSample s;
    utime += 1 + static_cast<std::int64_t>(rng.uniform(0, 50000));  // irregular
    s.utime = utime;
    for (int r = 0; r < 2; ++r) {
      s.odometry[r].vx = rng.uniform(-2, 2) * std::pow(10.0, rng.uniform(-12, 3));
      s.odometry[r].vy = rng.normal(1.0);
      if (k % 7 != 3) s.odometry[r].yaw_rate = rng.normal(0.01);  // sometimes missing
      s.odometry[r].height = 1.0 + rng.uniform(0, 1e-9);
    }
    if (k % 5 != 0) s.range = rng.uniform(0, 10);
    if (k % 4 != 1) {
      TruthSample t;
      t.has_poses = true;
      t.pose_i = Pose{rng.normal(3), rng.normal(3), rng.uniform(-30, 30), *s.odometry[0].height};
      t.pose_j = Pose{rng.normal(3), rng.normal(3), rng.uniform(-30, 30), *s.odometry[1].height};
      t.relative = relative_state(t.pose_i, t.pose_j);
      s.truth = t;
    }
    log.samples.push_back(s);
  }
  std::ostringstream out;
  write_flight_csv(log, out);
  const FlightLog back = parse(out.str());
  ASSERT_EQ(back.samples.size(), log.samples.size());
  for (std::size_t n = 0; n < log.samples.size(); ++n) {
    const auto& a = log.samples[n];
    const auto& b = back.samples[n];
    EXPECT_EQ(a.utime, b.utime);
    for (int r = 0; r < 2; ++r) {
      EXPECT_EQ(a.odometry[r].vx, b.odometry[r].vx) << n;  // optional<double> ==: bit-exact
      EXPECT_EQ(a.odometry[r].vy, b.odometry[r].vy);
      EXPECT_EQ(a.odometry[r].yaw_rate, b.odometry[r].yaw_rate);
      EXPECT_EQ(a.odometry[r].height, b.odometry[r].height);
    }
    EXPECT_EQ(a.range, b.range);
    ASSERT_EQ(a.truth.has_value(), b.truth.has_value()) << n;
    if (a.truth) {
      EXPECT_EQ(a.truth->pose_i.x, b.truth->pose_i.x);
      EXPECT_EQ(a.truth->pose_j.yaw, b.truth->pose_j.yaw);
      EXPECT_EQ(a.truth->relative, b.truth->relative);
    }
  }
}

TEST(FlightCsv, MissingValuesCommentsOrderAndExtraColumns) {
  const std::string text =
      "# a comment\r\n"
      "\r\n"
      "battery, range ,t,vjx,vjy,vix,viy\r\n"  // any order, spaces, unknown column, no hi/ri
      "12.1,,0.5,0.1,0.2,0.3,0.4\r\n"
      "n/a,2.5,0.75,,0.2,,0.4\r\n";  // junk in the ignored column is never parsed
  const FlightLog log = parse(text);
  ASSERT_EQ(log.samples.size(), 2u);
  EXPECT_EQ(log.stats.ignored_columns, std::vector<std::string>{"battery"});
  EXPECT_EQ(log.samples[0].utime, 500000);
  EXPECT_FALSE(log.samples[0].range);
  EXPECT_EQ(*log.samples[1].range, 2.5);
  EXPECT_FALSE(log.samples[1].odometry[1].vx);   // empty cell: missing
  EXPECT_FALSE(log.samples[1].odometry[0].vx);   // empty cell: missing
  EXPECT_EQ(*log.samples[1].odometry[0].vy, 0.4);
  EXPECT_FALSE(log.samples[0].odometry[0].height);  // no column
  EXPECT_FALSE(log.has_truth());
}

// Issue 20, item 7: a UTF-8 byte-order mark (spreadsheet exports) and CR-only or CRLF line
// ends read as the plain file does; a BOM is only taken off the first line.
TEST(FlightCsv, ByteOrderMarkAndEveryLineEndReadTheSame) {
  const std::string lf = "t,vix,viy,vjx,vjy,range\n# c\n0,0.1,0.2,0.3,0.4,2\n0.01,0,0,0,0,\n";
  const FlightLog plain = parse(lf);
  ASSERT_EQ(plain.samples.size(), 2u);
  auto with_ends = [&](const std::string& end) {
    std::string out;
    for (char c : lf) out += c == '\n' ? end : std::string(1, c);
    return out;
  };
  for (const std::string& text : {"\xEF\xBB\xBF" + lf, with_ends("\r"), with_ends("\r\n"),
                                  "\xEF\xBB\xBF" + with_ends("\r")}) {
    const FlightLog log = parse(text);
    ASSERT_EQ(log.samples.size(), plain.samples.size());
    for (std::size_t k = 0; k < log.samples.size(); ++k) {
      EXPECT_EQ(log.samples[k].utime, plain.samples[k].utime);
      EXPECT_EQ(log.samples[k].range, plain.samples[k].range);
      EXPECT_EQ(log.samples[k].odometry[1].vy, plain.samples[k].odometry[1].vy);
    }
  }
  // Line numbers count CR-only lines; a BOM anywhere else is not taken for one.
  EXPECT_THAT(error_of(with_ends("\r") + "0.02,0,0,x,0,1\r"), HasSubstr("flight.csv:5: column 'vjx'"));
  EXPECT_THAT(error_of("t,vix,viy,vjx,vjy,range\n\xEF\xBB\xBF" "0,0,0,0,0,1\n"),
              HasSubstr("flight.csv:2: column 't'"));
}

TEST(FlightCsv, NanMeansNoRangeAndNoTruthButIsAnErrorInVelocities) {
  const std::string truth_header = "t,vix,viy,vjx,vjy,range,xi,yi,yawi,xj,yj,yawj\n";
  const FlightLog log = parse(truth_header + "0,0,0,0,0,nan,1,2,3,4,5,NaN\n0.01,0,0,0,0,1.5,1,2,3,4,5,6\n");
  ASSERT_EQ(log.samples.size(), 2u);
  EXPECT_FALSE(log.samples[0].range);
  EXPECT_FALSE(log.samples[0].truth);  // one truth value NaN: no truth at that row
  EXPECT_EQ(count(log.stats.skipped_values, "incomplete ground truth"), 1);
  EXPECT_TRUE(log.samples[1].truth);

  const std::string e = error_of(std::string(kHeader) + "0,0,0,0,1,0,0,0,1,1\n0.01,nan,0,0,1,0,0,0,1,1\n");
  EXPECT_NE(e.find("flight.csv:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("column 'vix' (field 2)"), std::string::npos) << e;
  EXPECT_NE(e.find("value 'nan'"), std::string::npos) << e;
  EXPECT_NE(e.find("NaN is not allowed"), std::string::npos) << e;
}

TEST(FlightCsv, StrictErrorsNameFileLineColumnAndValue) {
  const std::string h = kHeader;
  struct Case {
    std::string text, expect[3];
  };
  const Case cases[] = {
      {h + "0,0,0,0,1,0,0,0,1,inf\n", {"flight.csv:2:", "column 'range' (field 10)", "value 'inf': infinite value"}},
      {h + "0,0,0,0,1,0,0,0,1,-0.25\n", {"flight.csv:2:", "column 'range'", "value '-0.25': negative range"}},
      {h + "0,0,0,0,1,0,-1e999,0,1,1\n", {"flight.csv:2:", "column 'vjy'", "infinite value"}},
      {h + "0,0,0,0,1,0,0,0,1,1\n0.02,0,0,0,1,0,0,0,1,1\n0.01,0,0,0,1,0,0,0,1,1\n",
       {"flight.csv:4:", "column 't' (field 1): value '0.01'", "non-monotonic time: not after 0.02 (line 3)"}},
      {h + "0.5,0,0,0,1,0,0,0,1,1\n0.5,0,0,0,1,0,0,0,1,1\n", {"flight.csv:3:", "value '0.5'", "non-monotonic time"}},
      {h + "0,0,0,0,1,0,0,0,1,1\n0.01,0,0,0,1,0,0\n", {"flight.csv:3:", "7 fields, the header has 10", "truncated"}},
      {h + "0,0,0,0,1,0,0,0,1,1\n0.01,0,0,0,1,0,0,0,1,1,5\n", {"flight.csv:3:", "11 fields", "header has 10"}},
      {h + "0,0,0.1.2,0,1,0,0,0,1,1\n", {"flight.csv:2:", "column 'viy'", "value '0.1.2': not a number"}},
      {h + ",0,0,0,1,0,0,0,1,1\n", {"flight.csv:2:", "column 't'", "missing time"}},
      {h + "nan,0,0,0,1,0,0,0,1,1\n", {"flight.csv:2:", "column 't'", "time must be finite"}},
      {"t,vix,viy,vjx,vjy\n0,0,0,0,0\n", {"flight.csv:1:", "required column 'range' is missing", "t,vix"}},
      {"vix,viy,vjx,vjy,range\n", {"flight.csv:1:", "required column 't'", "missing"}},
      {"t,vix,viy,vjx,vjy,range,vix\n", {"flight.csv:1:", "'vix' appears twice", "fields 2 and 7"}},
      {"t,vix,viy,vjx,vjy,range,xi,yi\n", {"flight.csv:1:", "ground-truth column 'yawi' is missing", "or none"}},
      {"# only a comment\n", {"flight.csv", "no header", ""}},
      {h, {"flight.csv", "no data rows", ""}},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    ASSERT_FALSE(e.empty()) << "no error for:\n" << c.text;
    for (const auto& x : c.expect) EXPECT_NE(e.find(x), std::string::npos) << "'" << x << "' not in: " << e;
  }
}

TEST(FlightCsv, SkipInvalidCountsWhatItDrops) {
  const std::string text = std::string(kHeader) +
                           "0,0,0,0,1,0,0,0,1,1\n"          // ok
                           "0.01,nan,0,0,1,0,0,0,1,-3\n"    // 2 bad cells: vix, range
                           "0.005,0,0,0,1,0,0,0,1,1\n"      // time back: row skipped
                           "0.02,0,0,0,1,0,0,0,1,inf\n"     // bad range cell
                           "0.03,0,0,0,1\n"                 // short row skipped
                           "abc,0,0,0,1,0,0,0,1,1\n"        // bad time: row skipped
                           "0.04,0,0,0,1,0,0,0,1,2\n";      // ok
  const FlightLog log = parse(text, true);
  ASSERT_EQ(log.samples.size(), 4u);
  EXPECT_EQ(log.samples[1].utime, 10000);
  EXPECT_FALSE(log.samples[1].odometry[0].vx);
  EXPECT_FALSE(log.samples[1].range);
  EXPECT_FALSE(log.samples[2].range);
  EXPECT_EQ(*log.samples[3].range, 2.0);
  EXPECT_EQ(count(log.stats.skipped_rows, "non-monotonic time"), 1);
  EXPECT_EQ(count(log.stats.skipped_rows, "wrong field count"), 1);
  EXPECT_EQ(count(log.stats.skipped_rows, "not a number"), 1);
  EXPECT_EQ(count(log.stats.skipped_values, "negative range"), 1);
  EXPECT_EQ(count(log.stats.skipped_values, "infinite value"), 1);
  EXPECT_EQ(count(log.stats.skipped_values,
                  "NaN is not allowed here (leave the cell empty for a missing value)"), 1);
  ASSERT_FALSE(log.stats.warnings.empty());
  EXPECT_NE(log.stats.warnings[0].find("flight.csv:3:"), std::string::npos);
}

// Irregular times, a 4-second range gap and missing velocities: replay predicts through,
// splits the long intervals into trial.dt sub-steps and reports the outage.
TEST(FlightCsv, ReplayHandlesGapsAndIrregularTimes) {
  std::string text = "t,vix,viy,vjx,vjy,range,hi,hj\n";
  double t = 0.0;
  int rows = 0;
  Rng rng(3);
  while (t < 10.0) {
    const bool gap = t > 3.0 && t < 7.0;
    std::string vix = (rows % 10 == 5) ? "" : "0.5";  // now and then missing: held
    text += std::to_string(t) + "," + vix + ",0,-0.3,0.4," + (gap ? "" : "2.0") + ",1,1\n";
    t += 0.005 + rng.uniform(0, 0.02);
    if (rows == 40) t += 1.5;  // an odometry gap too
    ++rows;
  }
  const FlightLog log = parse(text);
  const LoadedConfig cfg = load_config(std::nullopt);
  ReplayOptions opt;
  const ReplayOutput out = run_replay(log, cfg, opt);
  EXPECT_EQ(out.estimates.size(), log.samples.size());
  EXPECT_FALSE(out.result);  // no truth, no metrics
  const auto& est = out.report["estimator"];
  EXPECT_EQ(est["range_outages"].get<long>(), 1);
  EXPECT_GT(est["longest_range_gap_s"].get<double>(), 3.9);
  EXPECT_GT(est["split_intervals"].get<long>(), 0);   // > trial.dt intervals were split
  EXPECT_GT(est["prediction_substeps"].get<long>(), static_cast<long>(log.samples.size()));
  EXPECT_GT(out.report["held_values"]["i.vx"].get<long>(), 0);
  for (const auto& e : out.estimates) {
    ASSERT_TRUE(e.x.allFinite() && e.P.allFinite());
  }
  // During the gap the estimate says it predicts only.
  bool saw_gap = false;
  for (const auto& e : out.estimates) {
    if (e.utime > 3'500'000 && e.utime < 6'500'000) {
      EXPECT_FALSE(e.update.used);
      saw_gap = true;
    }
  }
  EXPECT_TRUE(saw_gap);
}

TEST(FlightCsv, UnderflowReadsAsZeroAndPlusSignIsAccepted) {
  const FlightLog log = parse("t,vix,viy,vjx,vjy,range\n0,1e-999,+2.5,4.9e-324,-0,\n");
  ASSERT_EQ(log.samples.size(), 1u);
  EXPECT_EQ(*log.samples[0].odometry[0].vx, 0.0);
  EXPECT_EQ(*log.samples[0].odometry[0].vy, 2.5);
  EXPECT_EQ(*log.samples[0].odometry[1].vx, 4.9e-324);  // the smallest subnormal
  EXPECT_TRUE(std::signbit(*log.samples[0].odometry[1].vy));
}

// Issue 20, item 4: an endless stream of bytes with no line end, standing in for a 1-GB file
// of NUL bytes; counts what the reader takes from it.
class EndlessBytes : public std::streambuf {
 public:
  explicit EndlessBytes(std::string prefix, char fill) : prefix_(std::move(prefix)), fill_(fill) {}
  std::size_t taken() const { return taken_; }

 protected:
  int_type underflow() override {
    chunk_.assign(4096, fill_);
    if (!prefix_.empty()) {
      chunk_ = prefix_;
      prefix_.clear();
    }
    setg(chunk_.data(), chunk_.data(), chunk_.data() + chunk_.size());
    taken_ += chunk_.size();
    return traits_type::to_int_type(chunk_[0]);
  }

 private:
  std::string prefix_, chunk_;
  char fill_;
  std::size_t taken_ = 0;
};

TEST(FlightCsv, ALineLongerThanTheCapIsAnErrorNamingFileAndLineNotReadWhole) {
  const std::string good = "t,vix,viy,vjx,vjy,range\n0,0,0,0,0,1\n";
  for (const bool skip : {false, true}) {
    EndlessBytes bytes(good, '\0');
    std::istream in(&bytes);
    CsvReadOptions opt;
    opt.skip_invalid = skip;
    try {
      read_flight_csv(in, "flight.csv", opt);
      FAIL() << "an endless line was read";
    } catch (const FlightLogError& e) {
      const std::string m = e.what();
      EXPECT_THAT(m, HasSubstr("flight.csv:3: line longer than 65536 bytes"));
      EXPECT_THAT(m, HasSubstr("it starts '\\x00\\x00\\x00"));
      EXPECT_LT(m.size(), 300u) << m;
    }
    // The reader stopped at the cap: at most one 4-KB chunk past it was taken.
    EXPECT_LE(bytes.taken(), good.size() + 65536 + 4096);
  }
  // The cap itself is a line: 65536 bytes read, 65537 refused.
  const std::string head = "t,vix,viy,vjx,vjy,range,";
  for (const std::size_t len : {std::size_t{65536}, std::size_t{65537}}) {
    const std::string header = head + std::string(len - head.size(), 'x');
    const std::string e = error_of(header + "\n0,0,0,0,0,1,a\n");
    if (len == 65536) {
      EXPECT_EQ(e, "");
    } else {
      EXPECT_THAT(e, HasSubstr("flight.csv:1: line longer than 65536 bytes"));
      EXPECT_THAT(e, HasSubstr("it starts 't,vix,viy,vjx,vjy,range,xxxxxxxxxxxxxxxx..."));
    }
  }
  // A long header's ignored column is kept cut, for the report.
  const FlightLog log = parse(head + std::string(1000, 'y') + "\n0,0,0,0,0,1,z\n");
  ASSERT_EQ(log.stats.ignored_columns.size(), 1u);
  EXPECT_EQ(log.stats.ignored_columns[0], std::string(80, 'y') + "... (1000 bytes)");
}

// Issue 20, item 4: what a message quotes of a file (a cell, a header) is escaped (\xNN, \r)
// and cut, so random bytes never reach the terminal raw.
TEST(FlightCsv, OffendingBytesAreEscapedAndCut) {
  auto all_printable = [](const std::string& m) {
    for (const char c : m)
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) return false;
    return true;
  };
  const std::string h = "t,vix,viy,vjx,vjy,range\n";
  const std::string binary("\x89PNG\x1a\x00\xff\tz", 9);
  std::string e = error_of(h + "0,0," + binary + ",0,0,1\n");
  EXPECT_THAT(e, HasSubstr("flight.csv:2: column 'viy' (field 3): value '\\x89PNG\\x1A\\x00\\xFF\\tz': "
                           "not a number"));
  EXPECT_TRUE(all_printable(e)) << e;
  e = error_of(h + "0,0," + std::string("\x01\xfe\t\x7f", 4) + ",0,0,1\n");
  EXPECT_THAT(e, HasSubstr("value '\\x01\\xFE\\t\\x7F': not a number"));
  e = error_of(h + "0,0," + std::string(10000, '7') + "x,0,0,1\n");
  EXPECT_THAT(e, HasSubstr("value '" + std::string(80, '7') + "... (10001 bytes)': not a number"));
  EXPECT_LT(e.size(), 250u);
  // A header of random bytes.
  Rng rng(5);
  std::string noise;
  for (int k = 0; k < 3000; ++k) {
    const auto b = static_cast<char>(static_cast<int>(rng.uniform(0, 256)));
    if (b != '\n' && b != '\r') noise += b;
  }
  e = error_of(noise + "\n0,1\n");
  EXPECT_THAT(e, HasSubstr("flight.csv:1:"));
  EXPECT_TRUE(all_printable(e)) << e;
  EXPECT_LT(e.size(), 600u) << e;
}

// Issue 20, item 5: a failed write (here a file-size limit: EFBIG, as a full disk gives
// ENOSPC) leaves neither PATH nor PATH.part, and the error names PATH and the reason.
TEST(FlightCsv, AFailedWriteLeavesNoFileAndNamesThePathAndTheReason) {
  FlightLog log;
  log.source = "generated";
  for (int k = 0; k < 2000; ++k) {
    FlightSample s;
    s.utime = 10000 * k;
    s.odometry[0].vx = 0.1 * k;
    s.odometry[1].vy = 1.0 / (k + 1);
    s.range = 2.0 + 1e-3 * k;
    log.samples.push_back(s);
  }
  const std::string dir = testing::TempDir() + "/obsloc_csv_write";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/f.csv";
  std::filesystem::remove(path);
  struct rlimit old {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string error;
  try {
    write_flight_csv(log, path);
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(error, path + ": writing failed: File too large; nothing written");
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".part"));
  // With room, the same call writes the whole file and no .part.
  write_flight_csv(log, path);
  EXPECT_EQ(read_flight_csv(path).samples.size(), 2000u);
  EXPECT_FALSE(std::filesystem::exists(path + ".part"));
  // A directory that does not exist: named, nothing created.
  try {
    write_flight_csv(log, dir + "/no/such/f.csv");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr(dir + "/no/such/f.csv: cannot open " + dir +
                                    "/no/such/f.csv.part for writing: No such file or directory"));
  }
}

TEST(FlightCsv, FileErrorsNameTheFile) {
  try {
    read_flight_csv("/nonexistent/flight.csv");
    FAIL() << "no error";
  } catch (const FlightLogError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/flight.csv"), std::string::npos);
  }
}

}  // namespace
}  // namespace obsloc
