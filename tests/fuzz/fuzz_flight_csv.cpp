// libFuzzer target: the flight-CSV reader (core/io/src/flight_log.cpp, docs/flight-csv.md), strict
// and lenient. Any text must read or throw FlightLogError. What is read must hold the reader's
// promises (strictly increasing times, finite values, no negative range) and survive
// write_flight_csv() + a strict re-read unchanged.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <sstream>
#include <string>

#include "fuzz_common.hpp"
#include "obsloc/io/flight_log.hpp"

namespace {

using obsloc::FlightLog;

bool finite_or_missing(const std::optional<double>& v) { return !v || std::isfinite(*v); }

void check_log(const FlightLog& log) {
  OBSLOC_FUZZ_CHECK(!log.samples.empty());
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const auto& s = log.samples[k];
    if (k > 0) OBSLOC_FUZZ_CHECK(s.utime > log.samples[k - 1].utime);
    for (const auto& o : s.odometry) {
      OBSLOC_FUZZ_CHECK(finite_or_missing(o.vx) && finite_or_missing(o.vy));
      OBSLOC_FUZZ_CHECK(finite_or_missing(o.yaw_rate) && finite_or_missing(o.height));
    }
    OBSLOC_FUZZ_CHECK(finite_or_missing(s.range));
    OBSLOC_FUZZ_CHECK(!s.range || *s.range >= 0.0);
  }
}

bool same(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || *a == *b);
}

void check_round_trip(const FlightLog& log) {
  std::ostringstream out;
  obsloc::write_flight_csv(log, out);
  std::istringstream in(out.str());
  FlightLog back;
  try {
    back = obsloc::read_flight_csv(in, "rewritten.csv");
  } catch (const obsloc::FlightLogError& e) {
    obsloc_fuzz::fail(std::string("the written CSV does not read back: ") + e.what());
  }
  OBSLOC_FUZZ_CHECK(back.samples.size() == log.samples.size());
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const auto& a = log.samples[k];
    const auto& b = back.samples[k];
    OBSLOC_FUZZ_CHECK(a.utime == b.utime);
    for (int r = 0; r < 2; ++r) {
      OBSLOC_FUZZ_CHECK(same(a.odometry[r].vx, b.odometry[r].vx));
      OBSLOC_FUZZ_CHECK(same(a.odometry[r].vy, b.odometry[r].vy));
      OBSLOC_FUZZ_CHECK(same(a.odometry[r].yaw_rate, b.odometry[r].yaw_rate));
      OBSLOC_FUZZ_CHECK(same(a.odometry[r].height, b.odometry[r].height));
    }
    OBSLOC_FUZZ_CHECK(same(a.range, b.range));
    OBSLOC_FUZZ_CHECK(a.truth.has_value() == b.truth.has_value());
  }
}

}  // namespace

void obsloc_fuzz::flight_csv(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (const bool lenient : {false, true}) {
    std::istringstream in(text);
    obsloc::CsvReadOptions options;
    options.skip_invalid = lenient;
    try {
      const FlightLog log = obsloc::read_flight_csv(in, "fuzz.csv", options);
      check_log(log);
      check_round_trip(log);
    } catch (const obsloc::FlightLogError&) {
      // the documented error
    } catch (const std::exception& e) {
      obsloc_fuzz::fail(std::string("unexpected exception: ") + e.what());
    }
  }
}

OBSLOC_FUZZ_ENTRY(flight_csv)
