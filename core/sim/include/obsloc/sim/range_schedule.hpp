// Shared UWB ranging: one range slot every `period_steps` steps for the whole swarm, the
// slots cycling through the ranging pairs (two-way ranging takes the channel in turn).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "obsloc/model/swarm.hpp"

namespace obsloc {

class RangeSchedule {
 public:
  // pairs: in slot order (ranging_pairs()); period_steps >= 1.
  RangeSchedule(std::vector<RobotPair> pairs, int period_steps);

  // The pair that ranges at the end of step `step` (1, 2, ...), if that step has a slot:
  // slot s = step / period_steps (when it divides) takes pairs[(s - 1) % pairs.size()].
  // With one pair this is today's "a range every period_steps".
  std::optional<RobotPair> at(std::int64_t step) const;

  const std::vector<RobotPair>& pairs() const { return pairs_; }
  int period_steps() const { return period_steps_; }

 private:
  std::vector<RobotPair> pairs_;
  int period_steps_;
};

}  // namespace obsloc
