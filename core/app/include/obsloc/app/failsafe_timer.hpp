// The live controller's failsafe clock (docs/live.md): after a timeout without an estimate, a
// zero-velocity command at once and then every period while no estimate comes. The pair's
// and the swarm's controller nodes both keep one.
#pragma once

#include <chrono>
#include <optional>

#include "obsloc/io/lcm_bus.hpp"

namespace obsloc {

class FailsafeTimer {
 public:
  FailsafeTimer(double timeout_s, double period_s) : timeout_s_(timeout_s), period_s_(period_s) {}
  void estimate_arrived(WallClock::time_point now) { last_estimate_ = now; }
  // An estimate was answered: true if that ends a failsafe episode.
  bool answered() {
    const bool was = active_;
    active_ = false;
    return was;
  }
  enum class Due { kNothing, kFirst, kRepeat };
  // What is due at `now` when no estimate waits; a zero command for kFirst and kRepeat.
  Due poll(WallClock::time_point now);
  // When the controller's loop must look again at the latest (bounded by `limit`).
  WallClock::time_point deadline(WallClock::time_point limit) const;
  bool active() const { return active_; }
  long episodes() const { return episodes_; }

 private:
  double timeout_s_, period_s_;
  std::optional<WallClock::time_point> last_estimate_;
  WallClock::time_point next_;
  bool active_ = false;
  long episodes_ = 0;
};

}  // namespace obsloc
