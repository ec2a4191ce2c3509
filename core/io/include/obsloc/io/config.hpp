// The configuration of a trial or campaign: the embedded default (the paper's set-up,
// core/config/default.yaml) with any subset overridden from a YAML file.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "obsloc/config/defaults.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/sim/metrics.hpp"
#include "obsloc/control/nmpc_params.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/control/task.hpp"

namespace obsloc {

// Every struct's initialisers are default.yaml's values (obsloc/config/defaults.hpp, generated
// from it); read_config fills them from the merged YAML, with each key's bounds.
// The bounds a configuration is checked against: the shortest step (message times are whole
// microseconds) and the most steps in one trial (every step is kept: about 60 bytes a step in
// memory, more in a log).
inline constexpr double kMinTrialDt = 1e-4;
inline constexpr long kMaxTrialSteps = 10'000'000;

struct TrialParams {
  double dt = defaults::trial::dt;              // s
  double duration = defaults::trial::duration;  // s
  int steps() const;       // duration / dt, rounded
};

struct Config {
  TrialParams trial;
  SimParams sim;
  EkfParams ekf;
  EstimatorParams estimator;
  RandomParams random;
  NmpcParams nmpc;
  TaskParams task;
  MetricsParams metrics;
};

// A configuration problem, naming where (file and line), the key and the value.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The embedded default configuration, with its comments.
const std::string& default_config_yaml();

struct LoadedConfig {
  Config config;
  std::string yaml;  // every value in effect, as YAML (for logs and campaign.json)
};

// A "dotted.key" = "value" override, applied after the file (for CLI options).
struct ConfigOverride {
  std::string key;
  std::string value;
  std::string source;  // e.g. "--scenario"
};

// Loads the default, then `text` (if any; named `source` in errors), then the overrides.
// Unknown keys, wrong types, non-finite and out-of-range values throw ConfigError.
LoadedConfig load_config_text(const std::optional<std::string>& text, const std::string& source,
                              const std::vector<ConfigOverride>& overrides = {});
// The same from a file path (no path: the default alone).
LoadedConfig load_config(const std::optional<std::string>& path,
                         const std::vector<ConfigOverride>& overrides = {});

}  // namespace obsloc
