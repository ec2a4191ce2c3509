// What produced a run (TRIAL_META), filled the same way by the trial, replay and the live
// simulator node.
#pragma once

#include <cstdint>
#include <string>

#include "obsloc/io/config.hpp"
#include "obsloc/io/records.hpp"

namespace obsloc {

// obsloc's version and git revision.
std::string obsloc_version();

// TRIAL_META at `utime`: the controller, the seed, the trial index (-1: a single run), the
// configuration's scenario and its whole YAML, and obsloc's version.
RunMeta run_meta(const std::string& controller, std::uint64_t seed, int trial,
                 const LoadedConfig& config, std::int64_t utime = 0);

}  // namespace obsloc
