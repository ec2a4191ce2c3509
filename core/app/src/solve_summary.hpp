// A run's solve times (replay's what-if controller): their count, median, p99 and maximum.
#pragma once

#include <algorithm>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/sim/metrics.hpp"

namespace obsloc {

struct SolveSummary {
  std::vector<double> ms;
  nlohmann::ordered_json to_json() const {
    nlohmann::ordered_json j;
    j["count"] = ms.size();
    j["median"] = percentile(ms, 0.5);
    j["p99"] = percentile(ms, 0.99);
    j["max"] = ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end());
    return j;
  }
};

}  // namespace obsloc
