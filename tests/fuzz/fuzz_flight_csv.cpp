// libFuzzer target: the flight-CSV readers (core/io/src/flight_log.cpp, the two-robot format;
// core/io/src/swarm_flight_csv.cpp, M robots; docs/flight-csv.md), strict and lenient, both on
// every input. Any text must read or throw FlightLogError. What is read must hold the reader's
// promises (strictly increasing times, finite values, no negative range; for the swarm also
// 3..8 robots, pairs a < b of them, whole ground truth) and survive the writer + a strict
// re-read unchanged.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <sstream>
#include <string>

#include "fuzz_common.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_csv.hpp"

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

// --- the swarm's format ---------------------------------------------------------------------
using obsloc::SwarmFlightLog;

bool same_bits(double a, double b) { return a == b && std::signbit(a) == std::signbit(b); }

void check_swarm_log(const SwarmFlightLog& log) {
  OBSLOC_FUZZ_CHECK(!log.samples.empty());
  OBSLOC_FUZZ_CHECK(log.robots >= 3 && log.robots <= obsloc::kMaxRobots);
  const auto M = static_cast<std::size_t>(log.robots);
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const auto& s = log.samples[k];
    if (k > 0) OBSLOC_FUZZ_CHECK(s.utime > log.samples[k - 1].utime);
    OBSLOC_FUZZ_CHECK(s.odometry.size() == M);
    for (std::size_t r = 0; r < M; ++r) {
      if (!s.odometry[r]) continue;
      const auto& o = *s.odometry[r];
      OBSLOC_FUZZ_CHECK(o.robot == static_cast<int>(r) && o.utime == s.utime);
      OBSLOC_FUZZ_CHECK(std::isfinite(o.vx) && std::isfinite(o.vy) && std::isfinite(o.yaw_rate) &&
                        std::isfinite(o.height));
    }
    for (std::size_t n = 0; n < s.ranges.size(); ++n) {
      const auto& r = s.ranges[n];
      OBSLOC_FUZZ_CHECK(r.from_robot >= 0 && r.from_robot < r.to_robot && r.to_robot < log.robots);
      OBSLOC_FUZZ_CHECK(std::isfinite(r.range) && r.range >= 0.0 && r.range <= obsloc::kMaxRange);
      if (n > 0) {  // pair order, one range of a pair
        const auto& p = s.ranges[n - 1];
        OBSLOC_FUZZ_CHECK(p.from_robot < r.from_robot || (p.from_robot == r.from_robot && p.to_robot < r.to_robot));
      }
    }
    if (s.truth) {
      OBSLOC_FUZZ_CHECK(s.truth->poses.size() == M && s.truth->relative.size() == M - 1);
      for (const auto& p : s.truth->poses)
        OBSLOC_FUZZ_CHECK(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw) && std::isfinite(p.height));
    }
  }
}

void check_swarm_round_trip(const SwarmFlightLog& log) {
  std::ostringstream out;
  obsloc::write_swarm_flight_csv(log, out);
  std::istringstream in(out.str());
  SwarmFlightLog back;
  try {
    back = obsloc::read_swarm_flight_csv(in, "rewritten.csv");
  } catch (const obsloc::FlightLogError& e) {
    obsloc_fuzz::fail(std::string("the written swarm CSV does not read back: ") + e.what());
  }
  OBSLOC_FUZZ_CHECK(back.robots == log.robots);
  OBSLOC_FUZZ_CHECK(back.samples.size() == log.samples.size());
  for (std::size_t k = 0; k < log.samples.size(); ++k) {
    const auto& a = log.samples[k];
    const auto& b = back.samples[k];
    OBSLOC_FUZZ_CHECK(a.utime == b.utime);
    for (std::size_t r = 0; r < a.odometry.size(); ++r) {
      OBSLOC_FUZZ_CHECK(a.odometry[r].has_value() == b.odometry[r].has_value());
      if (!a.odometry[r]) continue;
      OBSLOC_FUZZ_CHECK(same_bits(a.odometry[r]->vx, b.odometry[r]->vx) && same_bits(a.odometry[r]->vy, b.odometry[r]->vy));
      OBSLOC_FUZZ_CHECK(same_bits(a.odometry[r]->yaw_rate, b.odometry[r]->yaw_rate) &&
                        same_bits(a.odometry[r]->height, b.odometry[r]->height));
    }
    OBSLOC_FUZZ_CHECK(a.ranges.size() == b.ranges.size());
    for (std::size_t n = 0; n < a.ranges.size(); ++n) {
      OBSLOC_FUZZ_CHECK(a.ranges[n].from_robot == b.ranges[n].from_robot && a.ranges[n].to_robot == b.ranges[n].to_robot);
      OBSLOC_FUZZ_CHECK(same_bits(a.ranges[n].range, b.ranges[n].range));
    }
    OBSLOC_FUZZ_CHECK(a.truth.has_value() == b.truth.has_value());
    if (!a.truth) continue;
    for (std::size_t r = 0; r < a.truth->poses.size(); ++r) {
      const auto& p = a.truth->poses[r];
      const auto& q = b.truth->poses[r];
      OBSLOC_FUZZ_CHECK(same_bits(p.x, q.x) && same_bits(p.y, q.y) && same_bits(p.yaw, q.yaw) &&
                        same_bits(p.height, q.height));
    }
    OBSLOC_FUZZ_CHECK(a.truth->relative == b.truth->relative);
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
    std::istringstream swarm_in(text);
    try {
      const SwarmFlightLog log = obsloc::read_swarm_flight_csv(swarm_in, "fuzz.csv", options);
      check_swarm_log(log);
      check_swarm_round_trip(log);
    } catch (const obsloc::FlightLogError&) {
      // the documented error
    } catch (const std::exception& e) {
      obsloc_fuzz::fail(std::string("unexpected exception (swarm reader): ") + e.what());
    }
  }
}

OBSLOC_FUZZ_ENTRY(flight_csv)
