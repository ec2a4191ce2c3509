// Reading a swarm's LCM event log.
#include "obsloc/io/swarm_flight_log.hpp"

#include <algorithm>
#include <map>
#include <memory>

#include <fmt/format.h>

#include "lcm_messages.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/event_log.hpp"
#include "stray_times.hpp"

namespace obsloc {
namespace {

constexpr std::size_t kMaxWarnings = 20;

// The robot of an odometry channel, or -1.
int odometry_robot(const std::string& ch) {
  for (int r = 0; r < kMaxRobots; ++r)
    if (ch == channel::odometry(r)) return r;
  return -1;
}

}  // namespace

bool SwarmFlightLog::has_truth() const {
  return std::any_of(samples.begin(), samples.end(), [](const SwarmFlightSample& s) { return s.truth.has_value(); });
}

bool is_swarm_lcm_log(const std::string& path) {
  try {
    EventLogReader reader(path);
    EventLogEvent ev;
    for (int n = 0; n < 10000 && reader.next(ev); ++n) {
      if (ev.channel.rfind("SWARM_", 0) == 0 || odometry_robot(ev.channel) >= 2) return true;
    }
  } catch (const std::runtime_error&) {
  }
  return false;
}

SwarmFlightLog read_swarm_lcm_log(const std::string& path) {
  SwarmFlightLog log;
  log.source = path;
  auto& st = log.stats;
  st.format = "lcm";
  auto warn = [&](const std::string& msg) {
    if (st.warnings.size() < kMaxWarnings) st.warnings.push_back(msg);
  };
  std::unique_ptr<EventLogReader> reader;
  try {
    reader = std::make_unique<EventLogReader>(path);
  } catch (const std::runtime_error& e) {
    throw FlightLogError(e.what());
  }
  std::map<std::int64_t, SwarmFlightSample> samples;
  auto sample_at = [&](std::int64_t utime) -> SwarmFlightSample& {
    SwarmFlightSample& s = samples[utime];
    s.utime = utime;
    return s;
  };
  EventLogEvent ev;
  StrayTimeFilter stray;
  while (reader->next(ev)) {
    ++st.lines;
    const std::string& ch = ev.channel;
    auto event_msg = [&](const std::string& problem) {
      return fmt::format("{}: event {} (byte {}) on {}: {}; skipped", path, ev.index, ev.offset, ch, problem);
    };
    auto take = [&](auto& m) {
      if (!decode_message(ev.data.data(), ev.data.size(), m)) {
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
    // A time-stamped message waits until the events after it show whether its time fits the
    // recording's clock (stray_times.hpp).
    auto timed = [&](std::int64_t utime, StrayTimeFilter::Apply apply) {
      stray.push(utime, std::move(apply),
                 [&st, &warn, &path, ch, index = ev.index, offset = ev.offset, utime](std::int64_t clock) {
                   ++st.invalid[ch];
                   warn(stray_time_message(path, index, offset, ch, utime, clock));
                 });
    };
    if (const int robot = odometry_robot(ch); robot >= 0) {
      odometry_t m;
      if (!take(m)) continue;
      if (m.robot != robot) {
        ++st.invalid[ch];
        warn(event_msg(fmt::format("robot {} on the channel of robot {}", int{m.robot}, robot)));
        continue;
      }
      timed(m.utime, [&, ch, m, robot] {
        log.robots = std::max(log.robots, robot + 1);
        SwarmFlightSample& s = sample_at(m.utime);
        if (s.odometry.size() <= static_cast<std::size_t>(robot)) s.odometry.resize(static_cast<std::size_t>(robot) + 1);
        if (s.odometry[static_cast<std::size_t>(robot)]) ++st.duplicates[ch];
        s.odometry[static_cast<std::size_t>(robot)] = to_record(m);
      });
    } else if (ch == channel::kRange) {
      range_t m;
      if (!take(m)) continue;
      RangeRecord r = to_record(m);
      if (r.from_robot > r.to_robot) std::swap(r.from_robot, r.to_robot);
      timed(m.utime, [&, r] { sample_at(r.utime).ranges.push_back(r); });
    } else if (ch == channel::kSwarmGroundTruth) {
      swarm_truth_t m;
      if (!take(m)) continue;
      timed(m.utime, [&, ch, m] {
        SwarmFlightSample& s = sample_at(m.utime);
        if (s.truth) ++st.duplicates[ch];
        s.truth = to_record(m);
      });
    } else if (ch == channel::kSwarmEstimate) {
      swarm_estimate_t m;
      if (take(m)) timed(m.utime, [&log, r = to_record(m)] { log.estimates.push_back(r); });
    } else if (ch == channel::kTrialMeta) {
      trial_meta_t m;
      if (take(m) && !log.meta) log.meta = to_record(m);
    } else {
      ++st.other_channels[ch];
    }
  }
  stray.finish();
  for (const EventLogDamage& d : reader->damage()) {
    st.damage.push_back({d.offset, d.events_before, d.skipped, d.at_end, d.what});
    warn(d.describe(path));
  }
  st.truncated = reader->truncated();
  if (log.robots < 2) {
    throw FlightLogError(fmt::format("{}: no usable odometry of two or more robots in {} whole events",
                                     path, st.lines));
  }
  for (auto& [utime, s] : samples) {
    s.odometry.resize(static_cast<std::size_t>(log.robots));
    // A range with a robot that has no odometry in the log (a stray message on a live bus)
    // is counted and dropped, as any invalid message.
    const auto outside = [&](const RangeRecord& r) { return r.to_robot >= log.robots; };
    for (const RangeRecord& r : s.ranges) {
      if (!outside(r)) continue;
      ++st.invalid[channel::kRange];
      warn(fmt::format("{}: a range between robots {} and {} at utime {}, but only {} robots have "
                       "odometry; skipped", path, r.from_robot, r.to_robot, utime, log.robots));
    }
    s.ranges.erase(std::remove_if(s.ranges.begin(), s.ranges.end(), outside), s.ranges.end());
    const bool empty = s.ranges.empty() && !s.truth &&
                       std::none_of(s.odometry.begin(), s.odometry.end(), [](const auto& o) { return o.has_value(); });
    if (!empty) log.samples.push_back(std::move(s));
  }
  return log;
}

}  // namespace obsloc
