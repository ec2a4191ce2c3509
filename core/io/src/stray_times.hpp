// A recording's message times against the messages around them in the file. A short stretch
// of events whose times are far from the clock before and after it is a corrupt or stray time
// stamp (a bit flip, one message from another clock), not a gap in the recording: the LCM log
// readers drop it, counted and named, instead of predicting through it or refusing the log.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace obsloc {

// More than this between neighbouring events in the file: not one clock.
inline constexpr std::int64_t kStrayTimeUs = 60'000'000;
// A stretch of more than this many events on a clock of its own is a real jump, kept.
inline constexpr std::size_t kMaxStrayEvents = 16;

// Holds each time-stamped event back until the events after it in the file show whether its
// time fits, then applies or drops it, in file order. An event within kStrayTimeUs of the
// event before it continues that event's stretch; a stretch of at most kMaxStrayEvents events
// farther than kStrayTimeUs from the recording's clock (the last kept event, or at the start
// the first longer stretch) is dropped when the clock returns after it or at the end of the
// file; a longer one is kept (the recording's clock did jump).
class StrayTimeFilter {
 public:
  using Apply = std::function<void()>;
  // Called with the recording's clock the dropped event's time is far from.
  using Drop = std::function<void(std::int64_t clock_utime)>;

  void push(std::int64_t utime, Apply apply, Drop drop);
  // The end of the file: decides every event still held.
  void finish();
  std::size_t dropped() const { return dropped_; }

 private:
  struct Pending {
    std::int64_t utime;
    Apply apply;
    Drop drop;
  };
  using Stretch = std::vector<Pending>;
  void resolve(bool at_end);
  void keep(Stretch& s);
  void drop(Stretch& s, std::int64_t clock);

  std::optional<std::int64_t> clock_;  // the last kept event's time
  std::deque<Stretch> held_;
  std::size_t held_events_ = 0;
  std::size_t dropped_ = 0;
};

// FILE: event K (byte N) on CH: time T s, D s off the recording's clock around it (C s): ...
std::string stray_time_message(const std::string& path, std::int64_t index, std::int64_t offset,
                               const std::string& channel, std::int64_t utime, std::int64_t clock);

}  // namespace obsloc
