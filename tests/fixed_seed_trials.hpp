// Test helper: closed-loop trials of one controller on the suite's fixed seeds 1000, 1001, ...
// (statistical claims are checked over these, with margins).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "obsloc/io/config.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {

inline std::vector<TrialResult> fixed_seed_trials(const LoadedConfig& config, int n,
                                                  const std::string& controller = "random") {
  std::vector<TrialResult> results;
  for (int s = 0; s < n; ++s) {
    TrialSpec spec;
    spec.controller = controller;
    spec.seed = 1000 + static_cast<std::uint64_t>(s);
    results.push_back(run_trial(config, spec));
  }
  return results;
}

inline int converged_trials(const std::vector<TrialResult>& results) {
  int n = 0;
  for (const TrialResult& r : results) n += r.metrics.converged_all() ? 1 : 0;
  return n;
}

}  // namespace obsloc
