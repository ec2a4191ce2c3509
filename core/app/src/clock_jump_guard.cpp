// A new clock only on the word of several messages.
#include "obsloc/app/clock_jump_guard.hpp"

namespace obsloc {

bool ClockJumpGuard::off_clock(std::int64_t t, std::int64_t reset_us) {
  const bool agrees = first_ && (t > latest_ ? t - latest_ : latest_ - t) <= reset_us;
  if (!agrees) {
    first_ = t;
    latest_ = t;
    messages_ = 1;
    return false;
  }
  ++messages_;
  const bool advanced = t != *first_;
  if (t > latest_) latest_ = t;
  if (messages_ >= kClockConfirmMessages && advanced) {
    first_.reset();
    return true;
  }
  return false;
}

}  // namespace obsloc
