// A sweep's definition: the --set values whose product makes the cells, the base config, the
// campaign seeds, trials, controllers, robots and the baseline cell; each cell's configuration
// loaded and validated before anything runs. What sweep.json holds.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/io/config.hpp"

namespace obsloc {

// One --set KEY=V1,V2,...: a dotted config key and the values it takes, in order.
struct SweepSet {
  std::string key;
  std::vector<std::string> values;
  std::string text;  // as given, "nmpc.w_O=0.5,1", for messages
};

// Parses KEY=V1,V2,... A comma inside brackets or braces belongs to its value (a YAML list:
// task.formation=[1, 0],[2, 0]). Throws std::invalid_argument naming the text: no '=', an
// empty or ill-formed key, an empty value, a value given twice, unbalanced brackets.
SweepSet parse_sweep_set(const std::string& text);

// Parses campaign seeds: "1-20", "1,3,5" or both ("1-5,8"), non-negative integers, none
// twice, at most 100000. Throws std::invalid_argument naming the text and the bad part.
std::vector<std::uint64_t> parse_seed_list(const std::string& text);

// One cell: one value of every set.
struct SweepCell {
  std::string name;                 // e.g. "nmpc.w_O=0.5,nmpc.horizon=50" (cell_name)
  std::vector<std::string> values;  // one per set, in the sets' order
};

// A cell's directory name: KEY=VALUE joined by commas; in a value every byte but letters,
// digits and . _ + - is written %XX (so ',' and '=' in it and '/' never appear), and a name
// that would be longer than 200 bytes is refused (std::invalid_argument).
std::string cell_name(const std::vector<SweepSet>& sets, const std::vector<std::string>& values);

// The product of the sets' values, the first set's value varying slowest.
std::vector<SweepCell> sweep_cells(const std::vector<SweepSet>& sets);

struct SweepDefinition {
  std::vector<SweepSet> sets;
  std::optional<std::string> base_config;  // the text of --config BASE.yaml
  std::string base_config_source = "default config";  // its path, for messages
  std::vector<std::uint64_t> seeds;
  int trials = 30;
  std::vector<std::string> controllers{"nmpc", "random"};
  std::optional<int> robots;  // --robots M: sim.robots
  std::string baseline;       // a cell's name; empty: the first cell
};

// A definition checked whole: its cells and their configurations.
struct SweepPlan {
  SweepDefinition definition;  // baseline filled in
  std::vector<SweepCell> cells;
  std::vector<LoadedConfig> configs;  // one per cell

  int campaigns() const { return static_cast<int>(cells.size() * definition.seeds.size()); }
  // Trials of the whole sweep: cells x seeds x trials x controllers.
  long trials() const;
  // DIR/cells/<cell name>/seed-<S>: an ordinary campaign directory.
  std::string campaign_dir(const std::string& sweep_dir, std::size_t cell, std::uint64_t seed) const;
};

// Checks the definition and loads every cell's configuration (the base config, then the
// cell's --set values, then --robots) before anything runs. Throws std::invalid_argument for
// the definition (no --set, a key in two --set, no seeds, trials < 1, an unknown controller, a
// baseline that is no cell), ConfigError for a cell's configuration: the message names the
// --set and the value ("--set nmpc.w_O=0.5,abc: key 'nmpc.w_O': value 'abc' is not a number").
SweepPlan plan_sweep(const SweepDefinition& definition);

// sweep.json: sets, base config text, seeds, trials, controllers, robots, baseline, cells.
nlohmann::ordered_json definition_json(const SweepPlan& plan);

// The definition a sweep.json holds (definition_json's inverse), for the runs that read it
// back: a Slurm task, the merge, --status. Throws std::runtime_error naming `source` and the
// key when a key is missing or of the wrong type; plan_sweep then checks the values.
SweepDefinition definition_from_json(const nlohmann::ordered_json& j, const std::string& source);

// What differs between two sweep.json definitions (the baseline aside: it only chooses the
// reference of the comparison), as "'seeds' is [1,2] there, [1,2,3] here"; empty when equal.
std::string definition_difference(const nlohmann::ordered_json& there,
                                  const nlohmann::ordered_json& here);

}  // namespace obsloc
