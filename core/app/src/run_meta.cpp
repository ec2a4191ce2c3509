// TRIAL_META's contents.
#include "obsloc/app/run_meta.hpp"

#include "obsloc/app/version.hpp"

namespace obsloc {

std::string obsloc_version() { return std::string(kObslocVersion) + " (" + kObslocGitRevision + ")"; }

RunMeta run_meta(const std::string& controller, std::uint64_t seed, int trial,
                 const LoadedConfig& config, std::int64_t utime) {
  RunMeta m;
  m.utime = utime;
  m.controller = controller;
  m.seed = static_cast<std::int64_t>(seed);
  m.trial = trial;
  m.scenario = config.config.task.scenario;
  m.obsloc_version = obsloc_version();
  m.config_yaml = config.yaml;
  return m;
}

}  // namespace obsloc
