// Loading, merging and validating configuration files with yaml-cpp.
#include "obsloc/io/config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "obsloc/model/swarm.hpp"

namespace obsloc {
namespace {

enum class Kind { kNumber, kBool, kString };

bool parses_as_number(const YAML::Node& n) {
  double v;
  return n.IsScalar() && YAML::convert<double>::decode(n, v);
}

bool parses_as_bool(const YAML::Node& n) {
  bool v;
  return n.IsScalar() && YAML::convert<bool>::decode(n, v);
}

Kind kind_of(const YAML::Node& n) {
  if (parses_as_bool(n)) return Kind::kBool;
  if (parses_as_number(n)) return Kind::kNumber;
  return Kind::kString;
}

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::kNumber: return "a number";
    case Kind::kBool: return "true or false";
    case Kind::kString: return "a string";
  }
  return "?";
}

std::string where(const std::string& source, const YAML::Mark& mark) {
  if (mark.is_null()) return source;
  return fmt::format("{}:{}", source, mark.line + 1);
}

// A node as one short line for messages (a value can be a whole block of garbage).
std::string scalar_text(const YAML::Node& n) {
  std::string s;
  if (n.IsScalar()) {
    s = n.Scalar();
  } else {
    YAML::Node flow = YAML::Clone(n);  // a parsed node keeps its block style otherwise
    flow.SetStyle(YAML::EmitterStyle::Flow);
    YAML::Emitter e;
    e << flow;
    s = e.c_str();
  }
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  if (s.size() > 80) s.replace(77, std::string::npos, "...");
  return s;
}

// Where each key's value came from ("file:line", or "default").
using Locations = std::map<std::string, std::string>;

void check_scalar(const YAML::Node& def, const YAML::Node& user, const std::string& path,
                  const std::string& loc) {
  if (!user.IsScalar()) {
    throw ConfigError(fmt::format("{}: key '{}': expected {}, got {}", loc, path,
                                  kind_name(kind_of(def)), scalar_text(user)));
  }
  const Kind k = kind_of(def);
  if ((k == Kind::kNumber && !parses_as_number(user)) ||
      (k == Kind::kBool && !parses_as_bool(user))) {
    throw ConfigError(fmt::format("{}: key '{}': value '{}' is not {}", loc, path,
                                  user.Scalar(), kind_name(k)));
  }
}

// Copies `user` over `merged` (a clone of the default), checking keys, shapes and types.
void merge(YAML::Node merged, const YAML::Node& user, const std::string& prefix,
           const std::string& source, Locations& locations) {
  std::map<std::string, std::string> seen;  // key -> where, to refuse a key given twice
  for (const auto& kv : user) {
    if (!kv.first.IsScalar()) {
      throw ConfigError(fmt::format("{}: a key must be a name, got {}",
                                    where(source, kv.first.Mark()), scalar_text(kv.first)));
    }
    const std::string key = kv.first.Scalar();
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    const std::string loc = where(source, kv.first.Mark());
    if (const auto it = seen.find(key); it != seen.end()) {
      throw ConfigError(fmt::format("{}: key '{}' is given twice (first at {})", loc, path,
                                    it->second));
    }
    seen[key] = loc;
    const YAML::Node& lookup = merged;  // const access: never inserts a key
    YAML::Node def = lookup[key];
    if (!merged.IsMap() || !def.IsDefined() || def.IsNull()) {
      std::string known;
      for (const auto& d : merged) known += (known.empty() ? "" : ", ") + d.first.as<std::string>();
      throw ConfigError(fmt::format("{}: unknown key '{}' (known here: {})", loc, path, known));
    }
    const YAML::Node& value = kv.second;
    if (def.IsMap()) {
      if (!value.IsMap()) {
        throw ConfigError(fmt::format("{}: key '{}': expected a mapping of keys, got {}", loc,
                                      path, scalar_text(value)));
      }
      merge(def, value, path, source, locations);
    } else if (def.IsSequence()) {
      if (!value.IsSequence() || value.size() != def.size()) {
        throw ConfigError(fmt::format("{}: key '{}': expected a list of {} numbers, got {}", loc,
                                      path, def.size(), scalar_text(value)));
      }
      for (std::size_t i = 0; i < value.size(); ++i) {
        check_scalar(def[i], value[i], fmt::format("{}[{}]", path, i), loc);
      }
      merged[key] = YAML::Clone(value);
      locations[path] = loc;
    } else {
      check_scalar(def, value, path, loc);
      merged[key] = YAML::Clone(value);
      locations[path] = loc;
    }
  }
}

YAML::Node parse_yaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(fmt::format("{}: not valid YAML: {}", where(source, e.mark), e.msg));
  }
}

// Typed, range-checked access to the merged configuration.
class Reader {
 public:
  Reader(YAML::Node root, const Locations& locations) : root_(root), locations_(locations) {}

  double number(const std::string& path, double lo, double hi) const {
    const YAML::Node n = node(path);
    const double v = n.as<double>();
    if (!std::isfinite(v)) fail(path, n, "is not a finite number");
    if (v < lo || v > hi) fail(path, n, fmt::format("is outside [{}, {}]", lo, hi));
    return v;
  }
  double positive(const std::string& path, double hi = 1e9) const {
    const double v = number(path, 0.0, hi);
    if (!(v > 0.0)) fail(path, node(path), "must be > 0");
    return v;
  }
  int integer(const std::string& path, int lo, int hi) const {
    const double v = number(path, lo, hi);
    if (v != std::floor(v)) fail(path, node(path), "is not a whole number");
    return static_cast<int>(v);
  }
  bool boolean(const std::string& path) const { return node(path).as<bool>(); }
  std::string choice(const std::string& path, const std::vector<std::string>& options) const {
    const YAML::Node n = node(path);
    const std::string v = n.as<std::string>();
    for (const auto& o : options)
      if (v == o) return v;
    fail(path, n, fmt::format("is not one of: {}", fmt::join(options, ", ")));
  }
  Eigen::Vector3d vec3(const std::string& path, double lo, double hi) const {
    return vec<3>(path, lo, hi);
  }
  Eigen::Vector2d vec2(const std::string& path, double lo, double hi) const {
    return vec<2>(path, lo, hi);
  }
  YAML::Node value(const std::string& path) const { return node(path); }
  [[noreturn]] void fail(const std::string& path, const YAML::Node& n,
                         const std::string& problem) const {
    auto it = locations_.find(path);
    const std::string loc = it != locations_.end() ? it->second : "default config";
    const std::string shown = n.IsScalar() ? "'" + scalar_text(n) + "'" : scalar_text(n);
    throw ConfigError(fmt::format("{}: key '{}': value {} {}", loc, path, shown, problem));
  }

 private:
  template <int D>
  Eigen::Matrix<double, D, 1> vec(const std::string& path, double lo, double hi) const {
    const YAML::Node n = node(path);
    Eigen::Matrix<double, D, 1> out;
    for (int i = 0; i < D; ++i) {
      const double v = n[i].as<double>();
      if (!std::isfinite(v)) {
        fail(path, n, fmt::format("has entry [{}] = '{}', not a finite number", i, n[i].Scalar()));
      }
      if (v < lo || v > hi) {
        fail(path, n, fmt::format("has entry [{}] = '{}', outside [{}, {}]", i, n[i].Scalar(), lo, hi));
      }
      out[i] = v;
    }
    return out;
  }
  YAML::Node node(const std::string& path) const {
    YAML::Node n = root_;
    std::stringstream ss(path);
    std::string part;
    while (std::getline(ss, part, '.')) {
      const YAML::Node& parent = n;
      n.reset(parent[part]);  // rebind, do not assign through
    }
    if (!n.IsDefined()) throw ConfigError(fmt::format("internal: no config key '{}'", path));
    return n;
  }
  YAML::Node root_;
  const Locations& locations_;
};

// A duration in seconds that must be a whole number of steps of dt (its users convert it
// with obsloc::whole_steps); returns the seconds.
double whole_steps_seconds(const Reader& r, const std::string& path, double dt, double max_s) {
  const double seconds = r.number(path, 0.0, max_s);
  const double steps = seconds / dt;
  const double rounded = std::round(steps);
  if (std::abs(steps - rounded) > 1e-6 * std::max(1.0, rounded)) {
    r.fail(path, YAML::Node(fmt::format("{}", seconds)), fmt::format("is not a whole number of steps of {} s", dt));
  }
  return seconds;
}

// A list of two numbers in [lo, hi] with the first not above the second (`order` names them).
Eigen::Vector2d ordered_pair(const Reader& r, const std::string& path, double lo, double hi,
                             const char* order) {
  const Eigen::Vector2d v = r.vec2(path, lo, hi);
  if (!(v[0] <= v[1])) {
    YAML::Node shown;
    shown.push_back(fmt::format("{}", v[0]));
    shown.push_back(fmt::format("{}", v[1]));
    r.fail(path, shown, fmt::format("must be ordered {}", order));
  }
  return v;
}

void read_faults(const Reader& r, double dt, FaultParams& f) {
  const double max_rate = 1.0 / dt;  // a start probability of at most 1 a step
  f.dropout_probability = r.number("faults.dropout_probability", 0.0, 1.0);
  f.dropout_burst_rate = r.number("faults.dropout_burst_rate", 0.0, max_rate);
  f.dropout_burst_duration = whole_steps_seconds(r, "faults.dropout_burst_duration", dt, 1e4);
  f.nlos_burst_rate = r.number("faults.nlos_burst_rate", 0.0, max_rate);
  f.nlos_burst_duration = whole_steps_seconds(r, "faults.nlos_burst_duration", dt, 1e4);
  f.nlos_bias = ordered_pair(r, "faults.nlos_bias", 0.0, 100.0, "[min, max]");
  f.range_delay = whole_steps_seconds(r, "faults.range_delay", dt, 100.0);
  f.odometry_delay = whole_steps_seconds(r, "faults.odometry_delay", dt, 100.0);
  f.velocity_bias_i = r.vec3("faults.velocity_bias_i", -10.0, 10.0);
  f.velocity_bias_j = r.vec3("faults.velocity_bias_j", -10.0, 10.0);
  f.speed_scale_i = r.number("faults.speed_scale_i", 0.1, 10.0);
  f.speed_scale_j = r.number("faults.speed_scale_j", 0.1, 10.0);
  f.yaw_rate_scale_i = r.number("faults.yaw_rate_scale_i", 0.1, 10.0);
  f.yaw_rate_scale_j = r.number("faults.yaw_rate_scale_j", 0.1, 10.0);
  f.scale_walk_std = r.number("faults.scale_walk_std", 0.0, 1.0);
  f.range_scale = r.number("faults.range_scale", 0.1, 10.0);
  f.range_offset = r.number("faults.range_offset", -100.0, 100.0);
  f.range_outage = ordered_pair(r, "faults.range_outage", 0.0, 1e7, "[start, end]");
}

Config read_config(const Reader& r) {
  Config c;
  c.trial.dt = r.positive("trial.dt", 1.0);
  if (c.trial.dt < kMinTrialDt) {
    r.fail("trial.dt", r.value("trial.dt"),
           fmt::format("is below {} s, the shortest step (messages are stamped in microseconds)",
                       kMinTrialDt));
  }
  c.trial.duration = r.positive("trial.duration", 1e6);
  if (c.trial.duration < c.trial.dt) {
    r.fail("trial.duration", r.value("trial.duration"),
           fmt::format("is shorter than one step (trial.dt = {} s)", c.trial.dt));
  }
  if (const double steps = std::round(c.trial.duration / c.trial.dt); steps > static_cast<double>(kMaxTrialSteps)) {
    r.fail("trial.duration", r.value("trial.duration"),
           fmt::format("is {:.0f} steps of trial.dt = {} s, more than {} (a trial keeps every step: "
                       "a longer step or a shorter trial)", steps, c.trial.dt, kMaxTrialSteps));
  }

  c.sim.dt = c.trial.dt;
  c.sim.velocity_noise_std = r.number("sim.velocity_noise_std", 0.0, 10.0);
  c.sim.yaw_rate_noise_std = r.number("sim.yaw_rate_noise_std", 0.0, 10.0);
  c.sim.range_noise_std = r.number("sim.range_noise_std", 0.0, 10.0);
  c.sim.range_period_steps = r.integer("sim.range_period_steps", 1, 100000);
  c.sim.height_i = r.number("sim.height_i", -1e3, 1e3);
  c.sim.height_j = r.number("sim.height_j", -1e3, 1e3);
  c.sim.init_position_half_width = r.number("sim.init_position_half_width", 0.0, 1e3);
  c.sim.init_yaw_half_width = r.number("sim.init_yaw_half_width", 0.0, 100.0);
  c.sim.robots = r.integer("sim.robots", 2, kMaxRobots);
  c.sim.range_pairs = r.choice("sim.range_pairs", {"all", "star"});

  read_faults(r, c.trial.dt, c.sim.faults);

  c.ekf.initial_state = r.vec3("ekf.initial_state", -1e3, 1e3);
  c.ekf.P0_diag = r.vec3("ekf.P0_diag", 0.0, 1e6);
  if (!(c.ekf.P0_diag.minCoeff() > 0.0)) {
    r.fail("ekf.P0_diag", YAML::Node(), "must be > 0 on every entry");
  }
  c.ekf.velocity_std = r.positive("ekf.velocity_std", 10.0);
  c.ekf.yaw_rate_std = r.positive("ekf.yaw_rate_std", 10.0);
  c.ekf.range_std = r.positive("ekf.range_std", 10.0);
  c.ekf.gating = r.boolean("ekf.gating");
  c.ekf.gate_chi2 = r.positive("ekf.gate_chi2", 1e6);
  c.ekf.bias_states = r.boolean("ekf.bias_states");
  c.ekf.bias_velocity_std = r.positive("ekf.bias_velocity_std", 10.0);
  c.ekf.bias_yaw_rate_std = r.positive("ekf.bias_yaw_rate_std", 10.0);
  c.ekf.bias_velocity_walk_std = r.number("ekf.bias_velocity_walk_std", 0.0, 10.0);
  c.ekf.bias_yaw_rate_walk_std = r.number("ekf.bias_yaw_rate_walk_std", 0.0, 10.0);
  c.ekf.calibration_states = r.boolean("ekf.calibration_states");
  if (c.ekf.calibration_states && c.ekf.bias_states) {
    r.fail("ekf.calibration_states", r.value("ekf.calibration_states"),
           "cannot be on with ekf.bias_states (choose one)");
  }
  c.ekf.speed_gain_std = r.positive("ekf.speed_gain_std", 10.0);
  c.ekf.yaw_rate_gain_std = r.positive("ekf.yaw_rate_gain_std", 10.0);
  c.ekf.range_offset_std = r.positive("ekf.range_offset_std", 100.0);
  c.ekf.gain_walk_std = r.number("ekf.gain_walk_std", 0.0, 10.0);
  c.ekf.range_offset_walk_std = r.number("ekf.range_offset_walk_std", 0.0, 10.0);
  SensorCalibration& cal = c.estimator.calibration;
  cal.speed_gain_i = r.number("calibration.speed_gain_i", 0.1, 10.0);
  cal.speed_gain_j = r.number("calibration.speed_gain_j", 0.1, 10.0);
  cal.yaw_rate_gain_i = r.number("calibration.yaw_rate_gain_i", 0.1, 10.0);
  cal.yaw_rate_gain_j = r.number("calibration.yaw_rate_gain_j", 0.1, 10.0);
  cal.range_scale = r.number("calibration.range_scale", 0.1, 10.0);
  cal.range_offset = r.number("calibration.range_offset", -100.0, 100.0);

  c.estimator.kind = r.choice("estimator.kind", {"bank", "single"});
  c.estimator.swarm = r.choice("estimator.swarm", {"joint", "star"});
  c.estimator.bearings = r.integer("estimator.bearings", 1, 64);
  c.estimator.yaws = r.integer("estimator.yaws", 1, 64);
  c.estimator.prune_log_ratio = r.number("estimator.prune_log_ratio", -1e6, -1e-3);
  c.estimator.nis_cap = r.positive("estimator.nis_cap", 1e9);
  c.estimator.merge_distance = r.number("estimator.merge_distance", 0.0, 100.0);
  c.estimator.restart_median_nis = r.number("estimator.restart_median_nis", 0.0, 1e6);
  c.estimator.restart_window = r.integer("estimator.restart_window", 1, 1000000);
  c.estimator.restart_gated_run = r.integer("estimator.restart_gated_run", 1, 1000000);
  c.estimator.fusion_lag = whole_steps_seconds(r, "estimator.fusion_lag", c.trial.dt, 10.0);

  c.random.v_max = r.number("random.v_max", 0.0, 100.0);
  c.random.period = r.positive("random.period", 1e6);

  NmpcParams& n = c.nmpc;
  n.horizon = r.integer("nmpc.horizon", 2, 2000);
  n.dt = r.positive("nmpc.dt", 10.0);
  n.a_O = r.number("nmpc.a_O", 0.0, 1e6);
  n.eps_O = r.positive("nmpc.eps_O", 1e6);
  n.w_O = r.number("nmpc.w_O", 0.0, 1e9);
  n.w_U = r.number("nmpc.w_U", 0.0, 1e9);
  n.observability_distance_power = r.integer("nmpc.observability_distance_power", 0, 3);
  n.swarm_observability_pairs = r.choice("nmpc.swarm_observability_pairs", {"star", "all"});
  if (n.swarm_observability_pairs == "all" && (c.sim.range_pairs != "all" || c.estimator.swarm != "joint")) {
    r.fail("nmpc.swarm_observability_pairs", r.value("nmpc.swarm_observability_pairs"),
           fmt::format("needs sim.range_pairs: all and estimator.swarm: joint (here {} and {}): "
                       "a follower pair's range is fused only then",
                       c.sim.range_pairs, c.estimator.swarm));
  }
  n.swarm_observability_form = r.choice("nmpc.swarm_observability_form", {"sum", "soft_min"});
  n.swarm_observability_p = r.number("nmpc.swarm_observability_p", 1.0, 64.0);
  n.swarm_solver = r.choice("nmpc.swarm_solver", {"stagewise", "ceres"});
  n.w_C_follows_trace_P = r.boolean("nmpc.w_C_follows_trace_P");
  n.x_lower = r.vec3("nmpc.x_lower", -1e6, 1e6);
  n.x_upper = r.vec3("nmpc.x_upper", -1e6, 1e6);
  if (!(n.x_lower.array() < n.x_upper.array()).all()) {
    r.fail("nmpc.x_lower", YAML::Node(), "must be below nmpc.x_upper on every entry");
  }
  n.saturate_above_trace_P = r.number("nmpc.saturate_above_trace_P", 0.0, 1e9);
  n.d_safe = r.number("nmpc.d_safe", 0.0, 1e3);
  n.v_min = r.number("nmpc.v_min", -100.0, 100.0);
  n.v_max = r.number("nmpc.v_max", -100.0, 100.0);
  if (!(n.v_min < n.v_max)) r.fail("nmpc.v_min", YAML::Node(), "must be below nmpc.v_max");
  n.p_min = r.number("nmpc.p_min", -1e6, 1e6);
  n.p_max = r.number("nmpc.p_max", -1e6, 1e6);
  if (!(n.p_min < n.p_max)) r.fail("nmpc.p_min", YAML::Node(), "must be below nmpc.p_max");
  n.dynamics_weight = r.positive("nmpc.dynamics_weight", 1e12);
  n.d_safe_weight = r.number("nmpc.d_safe_weight", 0.0, 1e12);
  n.swarm_safety_rate = r.number("nmpc.swarm_safety_rate", 0.0, 1e6);
  n.position_bound_weight = r.positive("nmpc.position_bound_weight", 1e12);
  n.max_iterations = r.integer("nmpc.max_iterations", 1, 10000);
  n.max_solve_ms = r.number("nmpc.max_solve_ms", 0.0, 1e6);
  n.initial_trust_region_radius = r.positive("nmpc.initial_trust_region_radius", 1e16);
  n.line_search_iterations = r.integer("nmpc.line_search_iterations", 0, 1000);
  n.line_search_interpolation = r.choice("nmpc.line_search_interpolation", {"cubic", "quadratic"});
  if (c.sim.robots > 2 && n.swarm_solver == "stagewise" && n.line_search_interpolation == "cubic" &&
      n.line_search_iterations > 0) {
    r.fail("nmpc.line_search_interpolation", r.value("nmpc.line_search_interpolation"),
           "the swarm's stagewise solver (nmpc.swarm_solver) interpolates quadratically only; "
           "set nmpc.swarm_solver: ceres for cubic");
  }
  n.warm_start_states = r.choice("nmpc.warm_start_states", {"shift", "roll_out"});

  c.task.scenario = r.choice("task.scenario", {"localize", "formation"});
  c.task.formation = r.vec2("task.formation", -1e3, 1e3);
  c.task.w_C = r.number("task.w_C", 0.0, 1e9);
  c.task.circle_start = r.number("task.circle_start", 0.0, 1e9);
  c.task.circle_radius = r.number("task.circle_radius", 0.0, 1e3);

  c.metrics.position_threshold = r.positive("metrics.position_threshold", 1e3);
  c.metrics.yaw_threshold = r.positive("metrics.yaw_threshold", 10.0);
  c.metrics.last_window = r.positive("metrics.last_window", 1e6);
  return c;
}

}  // namespace

int TrialParams::steps() const { return static_cast<int>(std::llround(duration / dt)); }

LoadedConfig load_config_text(const std::optional<std::string>& text, const std::string& source,
                              const std::vector<ConfigOverride>& overrides) {
  YAML::Node merged = YAML::Clone(parse_yaml(default_config_yaml(), "default config"));
  Locations locations;
  if (text) {
    if (text->find_first_not_of(" \t\r\n") == std::string::npos) {
      throw ConfigError(fmt::format("{}: the file is empty", source));
    }
    const YAML::Node user = parse_yaml(*text, source);
    if (user.IsNull()) {
      throw ConfigError(fmt::format("{}: holds no settings (only comments?)", source));
    }
    if (!user.IsMap()) {
      throw ConfigError(fmt::format("{}: expected a mapping of sections (trial:, sim:, ...), got {}",
                                    where(source, user.Mark()), scalar_text(user)));
    }
    merge(merged, user, "", source, locations);
  }
  for (const auto& o : overrides) {
    // An override is a one-key YAML document built from the dotted key.
    YAML::Node nested = parse_yaml(o.value, o.source);
    std::vector<std::string> parts;
    std::stringstream ss(o.key);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
      YAML::Node up;
      up[*it] = nested;
      nested.reset(up);
    }
    merge(merged, nested, "", o.source, locations);
  }
  LoadedConfig out;
  out.config = read_config(Reader(merged, locations));
  YAML::Emitter e;
  e << merged;
  out.yaml = std::string(e.c_str()) + "\n";
  return out;
}

LoadedConfig load_config(const std::optional<std::string>& path,
                         const std::vector<ConfigOverride>& overrides) {
  if (!path) return load_config_text(std::nullopt, "default config", overrides);
  std::ifstream in(*path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("{}: cannot open the config file", *path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return load_config_text(buffer.str(), *path, overrides);
}

}  // namespace obsloc
