// Stray time stamps in a recording: short stretches of events off the clock around them.
#include "stray_times.hpp"

#include <cstdlib>

#include <fmt/format.h>

namespace obsloc {
namespace {

// A bound on the events held at the start of a file whose clock never settles.
constexpr std::size_t kMaxHeldEvents = 4096;

bool far(std::int64_t a, std::int64_t b) {
  // |a - b| without overflow: utimes are non-negative (negative ones are invalid messages).
  return (a > b ? a - b : b - a) > kStrayTimeUs;
}

}  // namespace

std::string stray_time_message(const std::string& path, std::int64_t index, std::int64_t offset,
                               const std::string& channel, std::int64_t utime, std::int64_t clock) {
  return fmt::format("{}: event {} (byte {}) on {}: time {:.6f} s, {:+.3f} s off the recording's "
                     "clock around it ({:.6f} s): a corrupt or stray time stamp; skipped",
                     path, index, offset, channel, static_cast<double>(utime) * 1e-6,
                     static_cast<double>(utime - clock) * 1e-6, static_cast<double>(clock) * 1e-6);
}

void StrayTimeFilter::push(std::int64_t utime, Apply apply, Drop drop) {
  if (held_.empty() && clock_ && !far(utime, *clock_)) {
    apply();
    clock_ = utime;
    return;
  }
  if (held_.empty() || far(utime, held_.back().back().utime)) held_.emplace_back();
  held_.back().push_back({utime, std::move(apply), std::move(drop)});
  ++held_events_;
  resolve(false);
}

void StrayTimeFilter::finish() { resolve(true); }

void StrayTimeFilter::keep(Stretch& s) {
  for (Pending& p : s) p.apply();
  clock_ = s.back().utime;
}

void StrayTimeFilter::drop(Stretch& s, std::int64_t clock) {
  for (Pending& p : s) p.drop(clock);
  dropped_ += s.size();
}

void StrayTimeFilter::resolve(bool at_end) {
  while (!held_.empty()) {
    Stretch& front = held_.front();
    if (!clock_) {
      // The start: the first stretch longer than kMaxStrayEvents sets the clock; the short
      // ones before it are kept if they are on its clock (a first event a little apart).
      std::size_t anchor = 0;
      while (anchor < held_.size() && held_[anchor].size() <= kMaxStrayEvents) ++anchor;
      if (anchor == held_.size()) {
        if (!at_end && held_events_ <= kMaxHeldEvents) return;
        keep(front);  // no clock to judge by: keep what there is
      } else {
        const std::int64_t t0 = held_[anchor].front().utime;
        for (std::size_t k = 0; k < anchor; ++k) {
          if (far(held_[k].front().utime, t0)) {
            drop(held_[k], t0);
          } else {
            keep(held_[k]);
          }
        }
        keep(held_[anchor]);
        for (std::size_t k = 0; k <= anchor; ++k) {
          held_events_ -= held_.front().size();
          held_.pop_front();
        }
        continue;
      }
    } else if (!far(front.front().utime, *clock_) || front.size() > kMaxStrayEvents) {
      keep(front);  // back on the clock, or a jump the following events confirm
    } else {
      // A short stretch off the clock: stray if the clock returns after it (or the file ends).
      bool returns = at_end;
      std::size_t after = 0;
      for (std::size_t k = 1; k < held_.size() && !returns; ++k) {
        returns = !far(held_[k].front().utime, *clock_);
        after += held_[k].size();
      }
      if (returns) {
        drop(front, *clock_);
      } else if (after + front.size() > kMaxStrayEvents || held_events_ > kMaxHeldEvents) {
        keep(front);  // the clock did not come back: the recording's clock jumped
      } else {
        return;  // wait for the events after it
      }
    }
    held_events_ -= front.size();
    held_.pop_front();
  }
}

}  // namespace obsloc
