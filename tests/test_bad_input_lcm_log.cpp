// Damaged LCM event logs (issue 7, bad input): cut in the middle of an event, a corrupt
// event header in the middle (bad sync word, impossible or huge lengths), garbage between
// events, an undecodable payload. The reader keeps every whole event, skips the damage to
// the next good event, and says where (byte offset, events before it) and what.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "obsloc/io/event_log.hpp"
#include "obsloc/io/flight_log.hpp"
#include "lcm_test_messages.hpp"

namespace obsloc {
namespace {

using test::command_input;
using test::command_message;
using test::odometry_message;
using test::range_message;

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using Bytes = std::vector<std::uint8_t>;

std::string temp_path(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / "obsloc_test_bad_lcm";
  fs::create_directories(dir);
  return (dir / name).string();
}

void put32(Bytes& b, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<std::uint8_t>(v >> s));
}
void put64(Bytes& b, std::uint64_t v) {
  put32(b, static_cast<std::uint32_t>(v >> 32));
  put32(b, static_cast<std::uint32_t>(v));
}

// One event in the LCM log format; data_len overrides the length field when given.
Bytes event_bytes(std::int64_t n, const std::string& channel, const Bytes& data,
                  std::int64_t data_len = -1) {
  Bytes b;
  put32(b, 0xEDA1DA01u);
  put64(b, static_cast<std::uint64_t>(n));
  put64(b, static_cast<std::uint64_t>(n));
  put32(b, static_cast<std::uint32_t>(channel.size()));
  put32(b, static_cast<std::uint32_t>(data_len >= 0 ? data_len : static_cast<std::int64_t>(data.size())));
  b.insert(b.end(), channel.begin(), channel.end());
  b.insert(b.end(), data.begin(), data.end());
  return b;
}

template <class Msg>
Bytes enc(const Msg& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

// A flight of `steps` samples: per step ODOMETRY_I, ODOMETRY_J, RANGE (3 events each).
struct Flight {
  Bytes bytes;
  std::vector<std::int64_t> offsets;  // byte offset of every event
};
Flight flight(int steps) {
  Flight f;
  std::int64_t n = 0;
  auto add = [&](const std::string& ch, const Bytes& data) {
    f.offsets.push_back(static_cast<std::int64_t>(f.bytes.size()));
    const Bytes e = event_bytes(n++, ch, data);
    f.bytes.insert(f.bytes.end(), e.begin(), e.end());
  };
  for (int k = 0; k < steps; ++k) {
    const std::int64_t u = k * 10000;
    add("ODOMETRY_I", enc(odometry_message(u, 0, 0.5, 0.0, 0.0, 1.0)));
    add("ODOMETRY_J", enc(odometry_message(u, 1, -0.5, 0.2, 0.0, 1.0)));
    add("RANGE", enc(range_message(u, 2.0)));
  }
  return f;
}

std::string write(const std::string& name, const Bytes& b) {
  const std::string path = temp_path(name);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  return path;
}

std::string all_warnings(const FlightLog& log) {
  std::string s;
  for (const auto& w : log.stats.warnings) s += w + "\n";
  return s;
}

long count_of(const std::map<std::string, long>& m, const std::string& k) {
  const auto it = m.find(k);
  return it == m.end() ? 0 : it->second;
}

TEST(BadInputLcmLog, CutInTheMiddleOfAnEventIsReadUpToTheCut) {
  Flight f = flight(10);
  const std::int64_t cut_event = 3 * 7 + 1;  // ODOMETRY_J of step 7
  const std::int64_t cut_at = f.offsets[cut_event] + 30;  // inside its header + channel
  f.bytes.resize(static_cast<std::size_t>(cut_at));
  const std::string path = write("cut.lcm", f.bytes);

  EventLogReader r(path);
  EventLogEvent ev;
  long n = 0;
  while (r.next(ev)) ++n;
  EXPECT_EQ(n, cut_event);
  ASSERT_EQ(r.damage().size(), 1u);
  EXPECT_TRUE(r.truncated());
  EXPECT_EQ(r.damage()[0].offset, f.offsets[cut_event]);
  EXPECT_EQ(r.damage()[0].events_before, cut_event);
  EXPECT_EQ(r.damage()[0].skipped, cut_at - f.offsets[cut_event]);
  const std::string msg = r.damage()[0].describe(path);
  EXPECT_THAT(msg, HasSubstr(path + ": byte " + std::to_string(f.offsets[cut_event])));
  EXPECT_THAT(msg, HasSubstr("cut off"));
  EXPECT_THAT(msg, HasSubstr("truncated"));
  EXPECT_THAT(msg, HasSubstr(std::to_string(cut_event) + " whole events"));

  const FlightLog log = read_lcm_flight_log(path);
  EXPECT_TRUE(log.stats.truncated);
  ASSERT_EQ(log.samples.size(), 8u);  // steps 0..7, step 7 with odometry i only
  EXPECT_TRUE(log.samples[7].odometry[0].vx.has_value());
  EXPECT_FALSE(log.samples[7].odometry[1].vx.has_value());
  EXPECT_THAT(all_warnings(log), HasSubstr("byte " + std::to_string(f.offsets[cut_event])));
  EXPECT_EQ(log.stats.to_json()["damage"][0]["offset"].get<std::int64_t>(), f.offsets[cut_event]);
}

TEST(BadInputLcmLog, BadSyncWordInTheMiddleSkipsOnlyThatEvent) {
  Flight f = flight(10);
  const std::size_t bad = 3 * 4 + 2;  // RANGE of step 4
  f.bytes[static_cast<std::size_t>(f.offsets[bad])] = 0x00;
  const std::string path = write("bad_sync.lcm", f.bytes);
  const FlightLog log = read_lcm_flight_log(path);
  EXPECT_FALSE(log.stats.truncated);
  ASSERT_EQ(log.stats.damage.size(), 1u);
  const auto& d = log.stats.damage[0];
  EXPECT_EQ(d.offset, f.offsets[bad]);
  EXPECT_EQ(d.events_before, static_cast<long>(bad));
  EXPECT_EQ(d.skipped, f.offsets[bad + 1] - f.offsets[bad]);
  EXPECT_FALSE(d.at_end);
  EXPECT_THAT(d.what, HasSubstr("bad sync word"));
  EXPECT_EQ(log.stats.lines, 29);  // every other event
  ASSERT_EQ(log.samples.size(), 10u);
  for (const auto& s : log.samples) EXPECT_EQ(s.range.has_value(), s.utime != 40000) << s.utime;
  const std::string w = all_warnings(log);
  EXPECT_THAT(w, HasSubstr(path + ": byte " + std::to_string(f.offsets[bad]) + ": bad sync word"));
  EXPECT_THAT(w, HasSubstr("after 14 whole events"));
}

TEST(BadInputLcmLog, HugeOrImpossibleLengthsInTheMiddleAreSkippedNotTrusted) {
  // lcm::LogFile allocates a claimed 2 GB and reads the rest of the file into it (and the
  // lcm module crashes on it); here the header is checked against the file first.
  struct Case {
    const char* name;
    int field_offset;  // within the header: 20 channel length, 24 data length
    std::uint32_t value;
    const char* what;
  };
  const Case cases[] = {
      {"huge_data.lcm", 24, 0x7fffffffu, "event claims"},
      {"negative_data.lcm", 24, 0xfffffff0u, "impossible data length -16"},
      {"zero_channel.lcm", 20, 0u, "impossible channel-name length 0"},
      {"huge_channel.lcm", 20, 5000u, "impossible channel-name length 5000"},
  };
  for (const auto& c : cases) {
    Flight f = flight(10);
    const std::size_t bad = 3 * 5;  // ODOMETRY_I of step 5
    Bytes& b = f.bytes;
    const auto at = static_cast<std::size_t>(f.offsets[bad]) + static_cast<std::size_t>(c.field_offset);
    for (int k = 0; k < 4; ++k) b[at + k] = static_cast<std::uint8_t>(c.value >> (24 - 8 * k));
    const std::string path = write(c.name, b);
    const FlightLog log = read_lcm_flight_log(path);
    ASSERT_EQ(log.stats.damage.size(), 1u) << c.name;
    EXPECT_EQ(log.stats.damage[0].offset, f.offsets[bad]) << c.name;
    EXPECT_THAT(log.stats.damage[0].what, HasSubstr(c.what)) << c.name;
    EXPECT_FALSE(log.stats.truncated) << c.name;
    EXPECT_EQ(log.stats.lines, 29) << c.name;
    ASSERT_EQ(log.samples.size(), 10u) << c.name;
    EXPECT_FALSE(log.samples[5].odometry[0].vx.has_value()) << c.name;
    EXPECT_TRUE(log.samples[6].odometry[0].vx.has_value()) << c.name;
  }
  // The same huge length on the last event: a truncated log.
  Flight f = flight(3);
  const Bytes last = event_bytes(99, "RANGE", enc(range_message(30000, 1.0)), 0x7fffffff);
  f.bytes.insert(f.bytes.end(), last.begin(), last.end());
  const FlightLog log = read_lcm_flight_log(write("huge_last.lcm", f.bytes));
  EXPECT_TRUE(log.stats.truncated);
  EXPECT_EQ(log.stats.lines, 9);
  EXPECT_THAT(all_warnings(log), HasSubstr("truncated"));
}

TEST(BadInputLcmLog, GarbageBetweenEventsIsSkippedWithAFakeSyncWordInIt) {
  Flight f = flight(6);
  const std::size_t at = static_cast<std::size_t>(f.offsets[9]);
  Bytes garbage = {'j', 'u', 'n', 'k', 0xED, 0xA1, 0xDA, 0x01, 0, 0, 0, 0, 0xff, 0xff,
                   0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0, 0, 0, 0, 0, 9, 9, 9, 9};
  f.bytes.insert(f.bytes.begin() + static_cast<std::ptrdiff_t>(at), garbage.begin(), garbage.end());
  const FlightLog log = read_lcm_flight_log(write("garbage.lcm", f.bytes));
  ASSERT_EQ(log.stats.damage.size(), 1u);
  EXPECT_EQ(log.stats.damage[0].offset, static_cast<std::int64_t>(at));
  EXPECT_EQ(log.stats.damage[0].skipped, static_cast<std::int64_t>(garbage.size()));
  EXPECT_EQ(log.stats.lines, 18);  // nothing lost
  EXPECT_EQ(log.samples.size(), 6u);
}

TEST(BadInputLcmLog, UndecodableAndInvalidMessagesNameEventByteAndChannel) {
  Flight f = flight(5);
  // Corrupt the fingerprint of the RANGE of step 2 (event 9, 1-based) inside its payload.
  const std::size_t ev = 3 * 2 + 2;
  const auto payload = static_cast<std::size_t>(f.offsets[ev]) + 28 + std::string("RANGE").size();
  f.bytes[payload] ^= 0xff;
  // Append an absurd range and one with an infinite value.
  const Bytes absurd = event_bytes(50, "RANGE", enc(range_message(40000 + 1, 2e6)));
  f.bytes.insert(f.bytes.end(), absurd.begin(), absurd.end());
  const std::int64_t inf_at = static_cast<std::int64_t>(f.bytes.size());
  const Bytes inf = event_bytes(51, "ODOMETRY_J", enc(odometry_message(50000, 1, INFINITY, 0, 0, 1)));
  f.bytes.insert(f.bytes.end(), inf.begin(), inf.end());
  const std::string path = write("payload.lcm", f.bytes);
  const FlightLog log = read_lcm_flight_log(path);
  EXPECT_TRUE(log.stats.damage.empty());
  EXPECT_EQ(count_of(log.stats.malformed, "RANGE"), 1);
  EXPECT_EQ(count_of(log.stats.invalid, "RANGE"), 1);
  EXPECT_EQ(count_of(log.stats.invalid, "ODOMETRY_J"), 1);
  const std::string w = all_warnings(log);
  EXPECT_THAT(w, HasSubstr(path + ": event 9 (byte " + std::to_string(f.offsets[ev]) +
                           ") on RANGE: does not decode as range_t; skipped"));
  EXPECT_THAT(w, HasSubstr("event 16 (byte "));
  EXPECT_THAT(w, HasSubstr("on RANGE: range above 100 km (impossible); skipped"));
  EXPECT_THAT(w, HasSubstr("event 17 (byte " + std::to_string(inf_at) +
                           ") on ODOMETRY_J: non-finite velocity; skipped"));
  ASSERT_EQ(log.samples.size(), 5u);  // the absurd range's time has no sample
  EXPECT_FALSE(log.samples[2].range.has_value());
  EXPECT_TRUE(log.samples[3].range.has_value());
}

TEST(BadInputLcmLog, ADamagedFirstSyncWordIsStillReadAsAnLcmLog) {
  Flight f = flight(4);
  f.bytes[1] = 0x00;  // the very first sync word
  const std::string path = write("bad_first.lcm", f.bytes);
  const FlightLog log = read_flight_log(path);
  EXPECT_EQ(log.stats.format, "lcm");
  ASSERT_EQ(log.stats.damage.size(), 1u);
  EXPECT_EQ(log.stats.damage[0].offset, 0);
  EXPECT_EQ(log.stats.lines, 11);
}

// Issue 20, item 4: the reader streams the file through a window of kWindow bytes. Events
// across the window's edges, a sync word split by it, and an event claiming more data than
// kMaxData (in a file that holds it, so only the cap refuses it) are all read as in memory.
TEST(BadInputLcmLog, StreamsThroughWindowsAndCapsAnEventsData) {
  const Flight big = flight(6000);  // about 1.4 MB: events across the 1-MiB window's edge
  ASSERT_GT(big.bytes.size(), EventLogReader::kWindow + 1000);
  {
    EventLogReader r(write("big.lcm", big.bytes));
    EventLogEvent ev;
    long n = 0;
    bool offsets_match = true;
    while (r.next(ev)) offsets_match = offsets_match && ev.offset == big.offsets[static_cast<std::size_t>(n++)];
    EXPECT_EQ(n, 18000);
    EXPECT_TRUE(offsets_match);
    EXPECT_TRUE(r.damage().empty());
    EXPECT_EQ(read_lcm_flight_log(write("big.lcm", big.bytes)).samples.size(), 6000u);
  }
  // Leading garbage whose end puts the first sync word across the window's edge.
  const Flight f = flight(3);
  for (std::size_t len = EventLogReader::kWindow - 4; len <= EventLogReader::kWindow; ++len) {
    Bytes b(len, 0x00);
    b.insert(b.end(), f.bytes.begin(), f.bytes.end());
    EventLogReader r(write("edge.lcm", b));
    EventLogEvent ev;
    long n = 0;
    while (r.next(ev)) ++n;
    EXPECT_EQ(n, 9) << len;
    ASSERT_EQ(r.damage().size(), 1u) << len;
    EXPECT_EQ(r.damage()[0].skipped, static_cast<std::int64_t>(len)) << len;
  }
  // An event claiming kMaxData + 1 bytes of data that the file holds (sparse), then 3 steps.
  const std::string path = temp_path("over_cap.lcm");
  {
    const Bytes head = event_bytes(0, "BIG", {}, EventLogReader::kMaxData + 1);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(head.data()), static_cast<std::streamsize>(head.size()));
  }
  fs::resize_file(path, fs::file_size(path) + EventLogReader::kMaxData + 1);
  {
    std::ofstream out(path, std::ios::binary | std::ios::app);
    out.write(reinterpret_cast<const char*>(f.bytes.data()), static_cast<std::streamsize>(f.bytes.size()));
  }
  const FlightLog log = read_lcm_flight_log(path);
  ASSERT_EQ(log.stats.damage.size(), 1u);
  EXPECT_EQ(log.stats.damage[0].offset, 0);
  EXPECT_THAT(log.stats.damage[0].what, HasSubstr("data length 16777217 above the 16 MiB"));
  EXPECT_EQ(log.stats.damage[0].skipped, 28 + 3 + EventLogReader::kMaxData + 1);
  EXPECT_EQ(log.stats.lines, 9);
  EXPECT_EQ(log.samples.size(), 3u);
  fs::remove(path);
}

TEST(BadInputLcmLog, NothingUsableIsAnErrorNamingTheFileAndTheDamage) {
  const Bytes cut = {0xED, 0xA1, 0xDA, 0x01, 0, 0, 0};
  const std::string path = write("only_cut.lcm", cut);
  try {
    read_lcm_flight_log(path);
    FAIL() << "no error";
  } catch (const FlightLogError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + ": no usable ODOMETRY_I / ODOMETRY_J"));
    EXPECT_THAT(e.what(), HasSubstr("byte 0"));
    EXPECT_THAT(e.what(), HasSubstr("cut off"));
  }
  EXPECT_THROW(read_lcm_flight_log(temp_path("does_not_exist.lcm")), FlightLogError);
}

}  // namespace
}  // namespace obsloc
