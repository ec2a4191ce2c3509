// A live node's clock against one stray message: a message time far off the node's clock (a
// restart more than kClockResetUs back, or a jump more than an hour ahead) moves the clock only
// when the messages after it confirm it, so that one corrupt or stray time stamp is dropped
// instead of starting a new filter twice (there and back).
#pragma once

#include <cstdint>
#include <optional>

namespace obsloc {

// Messages that must agree with a new clock (within kClockResetUs of each other, and not all
// at one time: the new clock has advanced) before a node accepts it.
inline constexpr int kClockConfirmMessages = 3;

class ClockJumpGuard {
 public:
  // A message at t, off the node's clock. True: the new clock is confirmed, the node starts
  // afresh there and takes this message; false: the message is held back (dropped).
  bool off_clock(std::int64_t t, std::int64_t reset_us);
  // A message on the node's clock: a held candidate was a stray.
  void on_clock() { first_.reset(); }
  // The first message of the candidate clock, if one is held.
  std::optional<std::int64_t> candidate() const { return first_; }

 private:
  std::optional<std::int64_t> first_;
  std::int64_t latest_ = 0;
  int messages_ = 0;
};

}  // namespace obsloc
