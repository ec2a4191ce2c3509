// The sweep's definition: parsing --set and --seeds, the cells and their names, each cell's
// configuration, sweep.json and what differs between two of them.
#include "obsloc/app/sweep_definition.hpp"

#include <algorithm>
#include <cctype>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

namespace obsloc {
using ojson = nlohmann::ordered_json;

namespace {

bool key_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.';
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

std::uint64_t parse_seed(const std::string& text, const std::string& part) {
  const std::string t = trim(part);
  if (t.empty() || !std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
      t.size() > 19) {
    throw std::invalid_argument(fmt::format(
        "--seeds '{}': '{}' is not a non-negative integer (expected e.g. 1-20 or 1,3,5)", text, part));
  }
  return std::stoull(t);
}

}  // namespace

SweepSet parse_sweep_set(const std::string& text) {
  SweepSet set;
  set.text = text;
  const auto eq = text.find('=');
  if (eq == std::string::npos) {
    throw std::invalid_argument(
        fmt::format("--set '{}': expected KEY=V1,V2,... (e.g. nmpc.w_O=0.5,1,2)", text));
  }
  set.key = trim(text.substr(0, eq));
  const bool key_ok = !set.key.empty() && std::all_of(set.key.begin(), set.key.end(), key_char) &&
                      set.key.front() != '.' && set.key.back() != '.' &&
                      set.key.find("..") == std::string::npos;
  if (!key_ok) {
    throw std::invalid_argument(fmt::format(
        "--set '{}': key '{}' is not a dotted config key (e.g. nmpc.horizon)", text, set.key));
  }
  const std::string values = text.substr(eq + 1);
  int depth = 0;
  std::string current;
  auto close_value = [&] {
    const std::string v = trim(current);
    if (v.empty()) {
      throw std::invalid_argument(fmt::format("--set '{}': an empty value", text));
    }
    if (std::find(set.values.begin(), set.values.end(), v) != set.values.end()) {
      throw std::invalid_argument(fmt::format("--set '{}': value '{}' is given twice", text, v));
    }
    set.values.push_back(v);
    current.clear();
  };
  for (char c : values) {
    if (c == '[' || c == '{') ++depth;
    if (c == ']' || c == '}') --depth;
    if (depth < 0) {
      throw std::invalid_argument(fmt::format("--set '{}': '{}' closes a bracket never opened", text, c));
    }
    if (c == ',' && depth == 0) {
      close_value();
    } else {
      current += c;
    }
  }
  if (depth != 0) throw std::invalid_argument(fmt::format("--set '{}': a bracket is not closed", text));
  close_value();
  return set;
}

std::vector<std::uint64_t> parse_seed_list(const std::string& text) {
  std::vector<std::uint64_t> seeds;
  std::set<std::uint64_t> seen;
  constexpr std::uint64_t kMaxSeeds = 100000;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t end = std::min(text.find(',', begin), text.size());
    const std::string part = text.substr(begin, end - begin);
    begin = end + 1;
    const auto dash = part.find('-');
    std::uint64_t lo = 0, hi = 0;
    if (dash == std::string::npos) {
      lo = hi = parse_seed(text, part);
    } else {
      lo = parse_seed(text, part.substr(0, dash));
      hi = parse_seed(text, part.substr(dash + 1));
      if (hi < lo) {
        throw std::invalid_argument(
            fmt::format("--seeds '{}': range '{}' ends before it starts", text, part));
      }
    }
    if (hi - lo >= kMaxSeeds || seeds.size() + (hi - lo + 1) > kMaxSeeds) {
      throw std::invalid_argument(fmt::format("--seeds '{}': more than {} seeds", text, kMaxSeeds));
    }
    for (std::uint64_t s = lo;; ++s) {
      if (!seen.insert(s).second) {
        throw std::invalid_argument(fmt::format("--seeds '{}': seed {} is given twice", text, s));
      }
      seeds.push_back(s);
      if (s == hi) break;
    }
  }
  return seeds;
}

std::string cell_name(const std::vector<SweepSet>& sets, const std::vector<std::string>& values) {
  std::string name;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    if (i > 0) name += ',';
    name += sets[i].key + '=';
    for (char c : values.at(i)) {
      const auto u = static_cast<unsigned char>(c);
      if (std::isalnum(u) != 0 || c == '.' || c == '_' || c == '+' || c == '-') {
        name += c;
      } else {
        name += fmt::format("%{:02X}", static_cast<unsigned>(u));
      }
    }
  }
  if (name.size() > 200) {
    throw std::invalid_argument(fmt::format(
        "the cell '{}...' would be a directory name of {} bytes (at most 200): fewer or shorter --set",
        name.substr(0, 60), name.size()));
  }
  return name;
}

std::vector<SweepCell> sweep_cells(const std::vector<SweepSet>& sets) {
  std::vector<SweepCell> cells;
  if (sets.empty()) return cells;
  std::vector<std::size_t> index(sets.size(), 0);
  while (true) {
    SweepCell cell;
    for (std::size_t i = 0; i < sets.size(); ++i) cell.values.push_back(sets[i].values.at(index[i]));
    cell.name = cell_name(sets, cell.values);
    cells.push_back(std::move(cell));
    // The last set varies fastest.
    std::size_t i = sets.size();
    while (i > 0) {
      --i;
      if (++index[i] < sets[i].values.size()) break;
      index[i] = 0;
      if (i == 0) return cells;
    }
  }
}

long SweepPlan::trials() const {
  return static_cast<long>(cells.size() * definition.seeds.size()) * definition.trials *
         static_cast<long>(definition.controllers.size());
}

std::string SweepPlan::campaign_dir(const std::string& sweep_dir, std::size_t cell,
                                    std::uint64_t seed) const {
  return fmt::format("{}/cells/{}/seed-{}", sweep_dir, cells.at(cell).name, seed);
}

SweepPlan plan_sweep(const SweepDefinition& definition) {
  SweepPlan plan;
  plan.definition = definition;
  const auto& d = definition;
  if (d.sets.empty()) throw std::invalid_argument("no --set KEY=V1,V2,...: a sweep needs at least one");
  for (std::size_t i = 0; i < d.sets.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (d.sets[i].key == d.sets[j].key) {
        throw std::invalid_argument(fmt::format("--set '{}' and --set '{}': the same key '{}' twice",
                                                d.sets[j].text, d.sets[i].text, d.sets[i].key));
      }
    }
    if (d.robots && d.sets[i].key == "sim.robots") {
      throw std::invalid_argument(fmt::format("--set '{}' and --robots: sim.robots twice", d.sets[i].text));
    }
  }
  if (d.seeds.empty()) throw std::invalid_argument("--seeds: no campaign seeds");
  if (d.trials < 1) throw std::invalid_argument("--trials must be at least 1");
  if (d.controllers.empty()) throw std::invalid_argument("--controllers: none given");
  for (std::size_t i = 0; i < d.controllers.size(); ++i) {
    const auto& c = d.controllers[i];
    if (c != "nmpc" && c != "random") {
      throw std::invalid_argument(fmt::format("--controllers: unknown controller '{}' (nmpc, random)", c));
    }
    if (std::find(d.controllers.begin(), d.controllers.begin() + static_cast<long>(i), c) !=
        d.controllers.begin() + static_cast<long>(i)) {
      throw std::invalid_argument(fmt::format("--controllers: '{}' is given twice", c));
    }
  }
  plan.cells = sweep_cells(d.sets);
  for (const auto& cell : plan.cells) {
    std::vector<ConfigOverride> overrides;
    for (std::size_t i = 0; i < d.sets.size(); ++i) {
      overrides.push_back({d.sets[i].key, cell.values[i], "--set " + d.sets[i].text});
    }
    if (d.robots) overrides.push_back({"sim.robots", std::to_string(*d.robots), "--robots"});
    plan.configs.push_back(load_config_text(d.base_config, d.base_config_source, overrides));
  }
  if (plan.definition.baseline.empty()) {
    plan.definition.baseline = plan.cells.front().name;
  } else if (std::none_of(plan.cells.begin(), plan.cells.end(),
                          [&](const SweepCell& c) { return c.name == d.baseline; })) {
    std::string names;
    for (const auto& c : plan.cells) names += (names.empty() ? "" : ", ") + c.name;
    throw std::invalid_argument(
        fmt::format("--baseline '{}': no such cell (the cells: {})", d.baseline, names));
  }
  return plan;
}

ojson definition_json(const SweepPlan& plan) {
  const auto& d = plan.definition;
  ojson j;
  j["sets"] = ojson::array();
  for (const auto& s : d.sets) j["sets"].push_back({{"key", s.key}, {"values", s.values}});
  j["base_config_yaml"] = d.base_config ? ojson(*d.base_config) : ojson();
  j["seeds"] = d.seeds;
  j["trials"] = d.trials;
  j["controllers"] = d.controllers;
  j["robots"] = d.robots ? ojson(*d.robots) : ojson();
  j["baseline"] = d.baseline;
  j["cells"] = ojson::array();
  for (const auto& c : plan.cells) j["cells"].push_back(c.name);
  return j;
}

SweepDefinition definition_from_json(const ojson& j, const std::string& source) {
  auto need = [&](const char* key, bool ok, const char* what) -> const ojson& {
    if (!j.is_object() || !j.contains(key) || !ok) {
      throw std::runtime_error(fmt::format("{}: key '{}' missing or not {}", source, key, what));
    }
    return j.at(key);
  };
  const auto has = [&](const char* key) { return j.is_object() && j.contains(key); };
  SweepDefinition d;
  for (const auto& s : need("sets", has("sets") && j.at("sets").is_array(), "a list")) {
    if (!s.is_object() || !s.contains("key") || !s["key"].is_string() || !s.contains("values") ||
        !s["values"].is_array()) {
      throw std::runtime_error(fmt::format("{}: 'sets': an entry without a key and values: {}", source, s.dump()));
    }
    SweepSet set;
    set.key = s["key"].get<std::string>();
    for (const auto& v : s["values"]) {
      if (!v.is_string()) throw std::runtime_error(fmt::format("{}: 'sets': value {} is no string", source, v.dump()));
      set.values.push_back(v.get<std::string>());
    }
    set.text = set.key + "=";
    for (std::size_t i = 0; i < set.values.size(); ++i) set.text += (i ? "," : "") + set.values[i];
    d.sets.push_back(std::move(set));
  }
  const ojson& base = need("base_config_yaml", has("base_config_yaml") &&
                           (j.at("base_config_yaml").is_null() || j.at("base_config_yaml").is_string()),
                           "text or null");
  if (base.is_string()) {
    d.base_config = base.get<std::string>();
    d.base_config_source = source + " (base_config_yaml)";
  }
  for (const auto& s : need("seeds", has("seeds") && j.at("seeds").is_array(), "a list")) {
    if (!s.is_number_integer() || (!s.is_number_unsigned() && s.get<std::int64_t>() < 0)) throw std::runtime_error(fmt::format("{}: 'seeds': {} is no seed", source, s.dump()));
    d.seeds.push_back(s.get<std::uint64_t>());
  }
  d.trials = need("trials", has("trials") && j.at("trials").is_number_integer(), "an integer").get<int>();
  d.controllers.clear();
  for (const auto& c : need("controllers", has("controllers") && j.at("controllers").is_array(), "a list")) {
    if (!c.is_string()) throw std::runtime_error(fmt::format("{}: 'controllers': {} is no name", source, c.dump()));
    d.controllers.push_back(c.get<std::string>());
  }
  const ojson& robots = need("robots", has("robots") && (j.at("robots").is_null() || j.at("robots").is_number_integer()),
                             "an integer or null");
  if (!robots.is_null()) d.robots = robots.get<int>();
  d.baseline = need("baseline", has("baseline") && j.at("baseline").is_string(), "a cell name").get<std::string>();
  return d;
}

std::string definition_difference(const ojson& there, const ojson& here) {
  for (const char* key : {"sets", "base_config_yaml", "seeds", "trials", "controllers", "robots"}) {
    const ojson a = there.value(key, ojson()), b = here.value(key, ojson());
    if (a != b) {
      auto show = [](const ojson& v) {
        std::string s = v.dump();
        return s.size() > 120 ? s.substr(0, 117) + "..." : s;
      };
      return fmt::format("'{}' is {} there, {} here", key, show(a), show(b));
    }
  }
  return "";
}

}  // namespace obsloc
