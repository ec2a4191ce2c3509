// The pieces every live node shares.
#include "live_node_parts.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "obsloc/estimation/estimator.hpp"

namespace obsloc::live {

MessageTime classify_message_time(std::int64_t t, std::optional<std::int64_t> pending,
                                  std::optional<std::int64_t> last) {
  const std::optional<std::int64_t> newest = pending ? pending : last;
  const bool behind = pending ? t < *pending : (last && t <= *last);
  if (!behind) {
    return newest && t - *newest > kMaxPredictionIntervalUs ? MessageTime::kJumpedAhead
                                                            : MessageTime::kInOrder;
  }
  return *newest - t > kClockResetUs ? MessageTime::kRestarted : MessageTime::kStale;
}

Admission admit_estimator_message(std::int64_t t, const std::string& channel,
                                  std::optional<std::int64_t> pending,
                                  std::optional<std::int64_t> last, ClockJumpGuard& guard,
                                  ChannelCounts& counts, const LogLine& log) {
  const MessageTime when = classify_message_time(t, pending, last);
  if (when == MessageTime::kInOrder || when == MessageTime::kStale) guard.on_clock();
  if (when == MessageTime::kStale) {
    ++counts.stale[channel];
    return Admission::kDrop;
  }
  if (when == MessageTime::kInOrder) return Admission::kKeep;
  // A clock that jumped (ahead by more than the runner predicts through, or back by more than
  // kClockResetUs) moves the node's clock only when the next messages confirm it: one stray
  // time stamp is dropped as invalid.
  const double now_s = seconds_of(pending ? *pending : *last);
  const bool first = !guard.candidate();
  if (!guard.off_clock(t, kClockResetUs)) {
    ++counts.invalid[channel];
    if (log && first) {
      log(fmt::format("estimator: {} at {:.3f} s, off the clock ({:.3f} s): dropped unless the "
                      "next messages confirm a new clock", channel, seconds_of(t), now_s));
    }
    return Admission::kDrop;
  }
  if (log) {
    log(fmt::format("estimator: clock {} ({:.3f} s -> {:.3f} s), confirmed by {} messages: new "
                    "filter", when == MessageTime::kJumpedAhead ? "jumped ahead" : "restarted",
                    now_s, seconds_of(t), kClockConfirmMessages));
  }
  return Admission::kNewClock;
}

MessageTime classify_estimate_time(std::int64_t t, std::optional<std::int64_t> newest) {
  if (!newest || t > *newest) return MessageTime::kInOrder;
  return *newest - t > kClockResetUs ? MessageTime::kRestarted : MessageTime::kStale;
}

void PacedLoop::run(LcmBus& bus, const StopFlag& stop, const std::function<bool()>& finished,
                    const std::function<bool()>& command_current,
                    const std::function<void()>& step) {
  const auto tick = wall(tick_s);
  const auto slack = std::max(tick, wall(0.02));
  auto next = WallClock::now() + tick;
  while (!stop() && !finished()) {
    while (!stop() && bus.handle_one(next)) {
    }
    if (lockstep && !command_current()) {
      const auto limit = WallClock::now() + wall(lockstep_timeout_s);
      while (!stop() && !command_current() && WallClock::now() < limit) bus.handle_one(limit);
      if (!command_current()) ++lockstep_timeouts;
    }
    if (stop()) break;
    step();
    next += tick;
    const auto now = WallClock::now();
    if (next + slack < now) {  // far behind (a stall): resume from now instead of bursting
      next = now;
      ++resyncs;
    }
  }
}

}  // namespace obsloc::live
