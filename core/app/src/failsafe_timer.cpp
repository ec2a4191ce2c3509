// The failsafe clock of the live controllers.
#include "obsloc/app/failsafe_timer.hpp"

#include <algorithm>

namespace obsloc {
namespace {

WallClock::duration wall(double seconds) {
  return std::chrono::duration_cast<WallClock::duration>(
      std::chrono::duration<double>(std::max(0.0, seconds)));
}

}  // namespace

FailsafeTimer::Due FailsafeTimer::poll(WallClock::time_point now) {
  if (!last_estimate_ || now - *last_estimate_ <= wall(timeout_s_)) return Due::kNothing;
  if (!active_) {
    active_ = true;
    ++episodes_;
    next_ = now + wall(period_s_);
    return Due::kFirst;
  }
  if (now < next_) return Due::kNothing;
  next_ = now + wall(period_s_);
  return Due::kRepeat;
}

WallClock::time_point FailsafeTimer::deadline(WallClock::time_point limit) const {
  if (active_) return std::min(limit, next_);
  if (last_estimate_) return std::min(limit, *last_estimate_ + wall(timeout_s_) + wall(1e-4));
  return limit;
}

}  // namespace obsloc
