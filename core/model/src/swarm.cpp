// The swarm's ranging pairs.
#include "obsloc/model/swarm.hpp"

#include <stdexcept>

namespace obsloc {

std::vector<RobotPair> ranging_pairs(int robots, const std::string& set) {
  if (robots < 2 || robots > kMaxRobots) {
    throw std::invalid_argument("robots must be in [2, " + std::to_string(kMaxRobots) + "], not " +
                                std::to_string(robots));
  }
  std::vector<RobotPair> pairs;
  if (set == "star") {
    for (int k = 1; k < robots; ++k) pairs.push_back({0, k});
  } else if (set == "all") {
    for (int a = 0; a < robots; ++a)
      for (int b = a + 1; b < robots; ++b) pairs.push_back({a, b});
  } else {
    throw std::invalid_argument("range pairs must be 'all' or 'star', not '" + set + "'");
  }
  return pairs;
}

}  // namespace obsloc
