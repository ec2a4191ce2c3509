// Private to app: what every live node shares, the pair's (live_nodes.cpp) and the swarm's
// (swarm_live_nodes.cpp): wall-clock helpers, handler subscription, publish-and-count, the
// ordering of message times (stale, restarted or jumped clocks) and the simulator's paced loop.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "obsloc/app/clock_jump_guard.hpp"
#include "obsloc/app/live_nodes.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/lcm_bus.hpp"

namespace obsloc::live {

inline WallClock::duration wall(double seconds) {
  using std::chrono::duration;
  using std::chrono::duration_cast;
  return duration_cast<WallClock::duration>(duration<double>(seconds > 0.0 ? seconds : 0.0));
}

inline double seconds_of(std::int64_t utime) { return static_cast<double>(utime) / 1e6; }

// Subscribes node->*handler to the valid records of `channel`.
template <class Record, class Node>
LcmBus::Subscription subscribe(LcmBus& bus, const std::string& channel, ChannelCounts& counts,
                               Node* node, void (Node::*handler)(const Record&, const std::string&)) {
  return bus.subscribe<Record>(channel, counts, [node, handler](const Record& r, const std::string& ch) {
    (node->*handler)(r, ch);
  });
}

// Publishes `r` on its channel and counts it.
template <class Record>
void publish_counted(LcmBus& bus, ChannelCounts& counts, const Record& r) {
  bus.publish(r);
  ++counts.published[channel::of(r)];
}

// Where a message's time t falls for an estimator whose open step is `pending` and whose last
// closed step is `last`.
enum class MessageTime {
  kInOrder,      // the open step or a later one
  kStale,        // behind the open (or last closed) step, within kClockResetUs: drop it
  kRestarted,    // more than kClockResetUs behind: the publisher's clock restarted
  kJumpedAhead,  // more than kMaxPredictionIntervalUs ahead: a jumped or corrupt clock
};
MessageTime classify_message_time(std::int64_t t, std::optional<std::int64_t> pending,
                                  std::optional<std::int64_t> last);

// What an estimator node does with a message at t (open step `pending`, last closed `last`):
// kDrop if stale (counted stale) or off the clock and not yet confirmed by the guard (counted
// invalid, logged once per candidate clock); kNewClock if it confirms a restarted or jumped
// clock (logged: the node then starts afresh); kKeep otherwise.
enum class Admission { kKeep, kDrop, kNewClock };
Admission admit_estimator_message(std::int64_t t, const std::string& channel,
                                  std::optional<std::int64_t> pending,
                                  std::optional<std::int64_t> last, ClockJumpGuard& guard,
                                  ChannelCounts& counts, const LogLine& log);

// A controller's view of an estimate at t, given the newest one it has (queued or answered):
// kInOrder if later, kStale if not later but within kClockResetUs, else kRestarted.
MessageTime classify_estimate_time(std::int64_t t, std::optional<std::int64_t> newest);

// The simulator's loop: ticks of `tick_s` wall seconds, messages handled in between; with
// `lockstep`, after each tick's deadline, waits up to `lockstep_timeout_s` for
// `command_current()`. Far behind schedule (a stall) it resumes from now instead of bursting.
struct PacedLoop {
  double tick_s = 0.01;
  bool lockstep = false;
  double lockstep_timeout_s = 1.0;
  long lockstep_timeouts = 0;
  long resyncs = 0;
  void run(LcmBus& bus, const StopFlag& stop, const std::function<bool()>& finished,
           const std::function<bool()>& command_current, const std::function<void()>& step);
};

}  // namespace obsloc::live
