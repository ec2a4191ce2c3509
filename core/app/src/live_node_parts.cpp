// The pieces every live node shares.
#include "live_node_parts.hpp"

#include <algorithm>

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
