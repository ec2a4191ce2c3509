// Corrupt or stray time stamps in LCM logs (issue 20, item 1): one event stamped hours away
// from the messages around it in the file is dropped, counted as invalid on its channel and
// named (file, event, byte, channel), instead of ending the replay; a jump that the following
// events confirm is kept.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lcm_test_messages.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_log.hpp"
#include "stray_times.hpp"

namespace obsloc {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using test::odometry_message;
using test::range_message;
using Bytes = std::vector<std::uint8_t>;

constexpr std::int64_t kHourUs = 3'600'000'000;

// --- the filter alone ------------------------------------------------------------------------

// Runs the filter over times in file order; returns the indices kept, in the order applied.
std::vector<int> kept(const std::vector<std::int64_t>& utimes, std::vector<int>* dropped = nullptr,
                      std::vector<std::int64_t>* clocks = nullptr) {
  std::vector<int> out;
  StrayTimeFilter f;
  for (int k = 0; k < static_cast<int>(utimes.size()); ++k) {
    f.push(utimes[static_cast<std::size_t>(k)], [&out, k] { out.push_back(k); },
           [dropped, clocks, k](std::int64_t clock) {
             if (dropped) dropped->push_back(k);
             if (clocks) clocks->push_back(clock);
           });
  }
  f.finish();
  return out;
}

std::vector<std::int64_t> steps(int n, std::int64_t from = 0) {
  std::vector<std::int64_t> u;
  for (int k = 0; k < n; ++k) u.push_back(from + k * 10'000);
  return u;
}

std::vector<int> all_but(int n, const std::vector<int>& gone) {
  std::vector<int> out;
  for (int k = 0; k < n; ++k)
    if (std::find(gone.begin(), gone.end(), k) == gone.end()) out.push_back(k);
  return out;
}

TEST(StrayTimes, OneEventHoursAheadInTheMiddleIsDropped) {
  std::vector<std::int64_t> u = steps(100);
  u[40] += 2 * kHourUs;
  std::vector<int> dropped;
  std::vector<std::int64_t> clocks;
  EXPECT_EQ(kept(u, &dropped, &clocks), all_but(100, {40}));
  EXPECT_EQ(dropped, std::vector<int>{40});
  EXPECT_EQ(clocks, std::vector<std::int64_t>{u[39]});
}

TEST(StrayTimes, StraysBackwardsAtTheStartAtTheEndAndSideBySideAreDropped) {
  std::vector<std::int64_t> u = steps(100, kHourUs);
  u[0] = 3;                  // the very first event, an hour early
  u[50] += 1LL << 40;        // a high bit flipped
  u[51] -= 30 * 60'000'000;  // and the next one half an hour early
  u[99] += 120'000'000;      // the last event two minutes late
  std::vector<int> dropped;
  EXPECT_EQ(kept(u, &dropped), all_but(100, {0, 50, 51, 99}));
  EXPECT_EQ(dropped, (std::vector<int>{0, 50, 51, 99}));
}

TEST(StrayTimes, AStepOfAnotherClockIsDroppedALongerStretchIsAJumpAndKept) {
  // One step of every channel (4 events) from another clock: stray.
  std::vector<std::int64_t> u = steps(50);
  for (int k = 20; k < 24; ++k) u[static_cast<std::size_t>(k)] = 2 * kHourUs + k;
  EXPECT_EQ(kept(u), all_but(50, {20, 21, 22, 23}));
  // 17 events on the new clock, more than kMaxStrayEvents: the recording's clock jumped.
  std::vector<std::int64_t> jump = steps(30);
  const std::vector<std::int64_t> later = steps(static_cast<int>(kMaxStrayEvents) + 1, 2 * kHourUs);
  jump.insert(jump.end(), later.begin(), later.end());
  EXPECT_EQ(kept(jump), all_but(static_cast<int>(jump.size()), {}));
  // A pause of ten minutes, the recording going on after it: kept.
  std::vector<std::int64_t> pause = steps(30);
  const std::vector<std::int64_t> resumed = steps(20, 600'000'000);
  pause.insert(pause.end(), resumed.begin(), resumed.end());
  EXPECT_EQ(kept(pause), all_but(50, {}));
}

TEST(StrayTimes, EveryEventIsDecidedOnceAndInFileOrder) {
  std::vector<std::int64_t> u = steps(200);
  for (int k = 7; k < 200; k += 23) u[static_cast<std::size_t>(k)] += 5 * kHourUs;
  std::vector<int> dropped;
  const std::vector<int> k = kept(u, &dropped);
  EXPECT_TRUE(std::is_sorted(k.begin(), k.end()));
  EXPECT_EQ(k.size() + dropped.size(), u.size());
  EXPECT_EQ(dropped.size(), 9u);
}

// --- the log readers --------------------------------------------------------------------------

void put32(Bytes& b, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(v >> s));
}
void put64(Bytes& b, std::uint64_t v) {
  put32(b, static_cast<std::uint32_t>(v >> 32));
  put32(b, static_cast<std::uint32_t>(v));
}

template <class Msg>
Bytes enc(const Msg& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

struct Log {
  Bytes bytes;
  std::vector<std::int64_t> offsets;
  std::int64_t n = 0;
  template <class Msg>
  void add(const std::string& ch, const Msg& m) {
    offsets.push_back(static_cast<std::int64_t>(bytes.size()));
    const Bytes data = enc(m);
    put32(bytes, 0xEDA1DA01u);
    put64(bytes, static_cast<std::uint64_t>(n));
    put64(bytes, static_cast<std::uint64_t>(n++));
    put32(bytes, static_cast<std::uint32_t>(ch.size()));
    put32(bytes, static_cast<std::uint32_t>(data.size()));
    bytes.insert(bytes.end(), ch.begin(), ch.end());
    bytes.insert(bytes.end(), data.begin(), data.end());
  }
  std::string write(const std::string& name) const {
    const fs::path dir = fs::path(testing::TempDir()) / "obsloc_test_stray_times";
    fs::create_directories(dir);
    const std::string path = (dir / name).string();
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    return path;
  }
};

std::string warnings_of(const std::vector<std::string>& w) {
  std::string s;
  for (const auto& x : w) s += x + "\n";
  return s;
}

TEST(StrayTimes, APairLogWithOneOdometryTwoHoursAheadReadsEveryOtherEvent) {
  Log log;
  const int stray_step = 30;
  std::int64_t stray_event = 0;
  for (int k = 0; k < 60; ++k) {
    const std::int64_t u = k * 10'000;
    if (k == stray_step) stray_event = log.n;
    log.add("ODOMETRY_I", odometry_message(k == stray_step ? u + 2 * kHourUs : u, 0, 0.5, 0, 0, 1));
    log.add("ODOMETRY_J", odometry_message(u, 1, -0.5, 0.2, 0, 1));
    log.add("RANGE", range_message(u, 2.0));
  }
  const std::string path = log.write("pair_stray.lcm");
  const FlightLog f = read_lcm_flight_log(path);
  ASSERT_EQ(f.samples.size(), 60u);  // no sample two hours ahead
  EXPECT_EQ(f.samples.back().utime, 59 * 10'000);
  EXPECT_FALSE(f.samples[stray_step].odometry[0].vx.has_value());  // dropped, not moved
  EXPECT_TRUE(f.samples[stray_step].odometry[1].vx.has_value());
  EXPECT_EQ(f.stats.invalid.at("ODOMETRY_I"), 1);
  EXPECT_THAT(warnings_of(f.stats.warnings),
              HasSubstr(path + ": event " + std::to_string(stray_event + 1) + " (byte " +
                        std::to_string(log.offsets[static_cast<std::size_t>(stray_event)]) +
                        ") on ODOMETRY_I: time 7200.300000 s, +7200.010 s off the recording's "
                        "clock around it (0.290000 s): a corrupt or stray time stamp; skipped"));
}

TEST(StrayTimes, ASwarmLogDropsAStrayOdometryAndRange) {
  Log log;
  for (int k = 0; k < 40; ++k) {
    const std::int64_t u = k * 10'000;
    for (int r = 0; r < 3; ++r) {
      const std::int64_t t = (k == 10 && r == 2) ? u + 3 * kHourUs : u;
      log.add(channel::odometry(r), odometry_message(t, r, 0.1 * r, 0, 0, 1));
    }
    log.add("RANGE", range_message(k == 20 ? u + 5 * kHourUs : u, 2.0));
  }
  const std::string path = log.write("swarm_stray.lcm");
  const SwarmFlightLog f = read_swarm_lcm_log(path);
  EXPECT_EQ(f.robots, 3);
  ASSERT_EQ(f.samples.size(), 40u);
  EXPECT_FALSE(f.samples[10].odometry[2].has_value());
  EXPECT_TRUE(f.samples[20].ranges.empty());
  EXPECT_EQ(f.stats.invalid.at(channel::odometry(2)), 1);
  EXPECT_EQ(f.stats.invalid.at("RANGE"), 1);
  const std::string w = warnings_of(f.stats.warnings);
  EXPECT_THAT(w, HasSubstr("on " + channel::odometry(2) + ": time 10800.100000 s"));
  EXPECT_THAT(w, HasSubstr("on RANGE: time 18000.200000 s"));
}

}  // namespace
}  // namespace obsloc
