// The shared ranging slots.
#include "obsloc/sim/range_schedule.hpp"

#include <stdexcept>
#include <utility>

namespace obsloc {

RangeSchedule::RangeSchedule(std::vector<RobotPair> pairs, int period_steps)
    : pairs_(std::move(pairs)), period_steps_(period_steps) {
  if (pairs_.empty()) throw std::invalid_argument("range schedule: no pairs");
  if (period_steps_ < 1) throw std::invalid_argument("range schedule: period_steps must be >= 1");
}

std::optional<RobotPair> RangeSchedule::at(std::int64_t step) const {
  if (step <= 0 || step % period_steps_ != 0) return std::nullopt;
  const std::int64_t slot = step / period_steps_;
  return pairs_[static_cast<std::size_t>((slot - 1) % static_cast<std::int64_t>(pairs_.size()))];
}

}  // namespace obsloc
