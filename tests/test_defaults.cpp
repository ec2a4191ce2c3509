// One source for each default (core/config/default.yaml): the parameter structs' initialisers
// are its values (obsloc/config/defaults.hpp, generated from it at build time), and each key
// is read into the field of its own name.
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {

using Value = std::variant<bool, int, double, std::string, std::vector<double>>;

Value value_of(bool v) { return v; }
Value value_of(int v) { return v; }
Value value_of(double v) { return v; }
Value value_of(const std::string& v) { return v; }
template <int N>
Value value_of(const Eigen::Matrix<double, N, 1>& v) {
  return std::vector<double>(v.data(), v.data() + N);
}

std::string text(const Value& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::string>) {
          return "'" + x + "'";
        } else if constexpr (std::is_same_v<T, std::vector<double>>) {
          std::string s = "[";
          for (double d : x) s += (s.size() > 1 ? ", " : "") + std::to_string(d);
          return s + "]";
        } else {
          return std::to_string(x);
        }
      },
      v);
}

using Field = std::function<Value(const Config&)>;

// "section.key" -> the field of that name: the key is the member's own name (#member), so an
// entry here is also the check that YAML and C++ name the setting alike.
#define OBSLOC_FIELD(section, object, member) \
  {#section "." #member, [](const Config& c) { return value_of(c.object.member); }}

const std::map<std::string, Field>& fields() {
  static const std::map<std::string, Field> table = {
      OBSLOC_FIELD(trial, trial, dt),
      OBSLOC_FIELD(trial, trial, duration),
      OBSLOC_FIELD(sim, sim, velocity_noise_std),
      OBSLOC_FIELD(sim, sim, yaw_rate_noise_std),
      OBSLOC_FIELD(sim, sim, range_noise_std),
      OBSLOC_FIELD(sim, sim, range_period_steps),
      OBSLOC_FIELD(sim, sim, height_i),
      OBSLOC_FIELD(sim, sim, height_j),
      OBSLOC_FIELD(sim, sim, init_position_half_width),
      OBSLOC_FIELD(sim, sim, init_yaw_half_width),
      OBSLOC_FIELD(sim, sim, robots),
      OBSLOC_FIELD(sim, sim, range_pairs),
      OBSLOC_FIELD(faults, sim.faults, dropout_probability),
      OBSLOC_FIELD(faults, sim.faults, dropout_burst_rate),
      OBSLOC_FIELD(faults, sim.faults, dropout_burst_duration),
      OBSLOC_FIELD(faults, sim.faults, nlos_burst_rate),
      OBSLOC_FIELD(faults, sim.faults, nlos_burst_duration),
      OBSLOC_FIELD(faults, sim.faults, nlos_bias),
      OBSLOC_FIELD(faults, sim.faults, range_delay),
      OBSLOC_FIELD(faults, sim.faults, odometry_delay),
      OBSLOC_FIELD(faults, sim.faults, velocity_bias_i),
      OBSLOC_FIELD(faults, sim.faults, velocity_bias_j),
      OBSLOC_FIELD(faults, sim.faults, speed_scale_i),
      OBSLOC_FIELD(faults, sim.faults, speed_scale_j),
      OBSLOC_FIELD(faults, sim.faults, yaw_rate_scale_i),
      OBSLOC_FIELD(faults, sim.faults, yaw_rate_scale_j),
      OBSLOC_FIELD(faults, sim.faults, scale_walk_std),
      OBSLOC_FIELD(faults, sim.faults, range_scale),
      OBSLOC_FIELD(faults, sim.faults, range_offset),
      OBSLOC_FIELD(faults, sim.faults, range_outage),
      OBSLOC_FIELD(ekf, ekf, initial_state),
      OBSLOC_FIELD(ekf, ekf, P0_diag),
      OBSLOC_FIELD(ekf, ekf, velocity_std),
      OBSLOC_FIELD(ekf, ekf, yaw_rate_std),
      OBSLOC_FIELD(ekf, ekf, range_std),
      OBSLOC_FIELD(ekf, ekf, gating),
      OBSLOC_FIELD(ekf, ekf, gate_chi2),
      OBSLOC_FIELD(ekf, ekf, bias_states),
      OBSLOC_FIELD(ekf, ekf, bias_velocity_std),
      OBSLOC_FIELD(ekf, ekf, bias_yaw_rate_std),
      OBSLOC_FIELD(ekf, ekf, bias_velocity_walk_std),
      OBSLOC_FIELD(ekf, ekf, bias_yaw_rate_walk_std),
      OBSLOC_FIELD(ekf, ekf, calibration_states),
      OBSLOC_FIELD(ekf, ekf, speed_gain_std),
      OBSLOC_FIELD(ekf, ekf, yaw_rate_gain_std),
      OBSLOC_FIELD(ekf, ekf, range_offset_std),
      OBSLOC_FIELD(ekf, ekf, gain_walk_std),
      OBSLOC_FIELD(ekf, ekf, range_offset_walk_std),
      OBSLOC_FIELD(calibration, estimator.calibration, speed_gain_i),
      OBSLOC_FIELD(calibration, estimator.calibration, speed_gain_j),
      OBSLOC_FIELD(calibration, estimator.calibration, yaw_rate_gain_i),
      OBSLOC_FIELD(calibration, estimator.calibration, yaw_rate_gain_j),
      OBSLOC_FIELD(calibration, estimator.calibration, range_scale),
      OBSLOC_FIELD(calibration, estimator.calibration, range_offset),
      OBSLOC_FIELD(estimator, estimator, kind),
      OBSLOC_FIELD(estimator, estimator, swarm),
      OBSLOC_FIELD(estimator, estimator, bearings),
      OBSLOC_FIELD(estimator, estimator, yaws),
      OBSLOC_FIELD(estimator, estimator, prune_log_ratio),
      OBSLOC_FIELD(estimator, estimator, nis_cap),
      OBSLOC_FIELD(estimator, estimator, merge_distance),
      OBSLOC_FIELD(estimator, estimator, restart_median_nis),
      OBSLOC_FIELD(estimator, estimator, restart_window),
      OBSLOC_FIELD(estimator, estimator, restart_gated_run),
      OBSLOC_FIELD(estimator, estimator, fusion_lag),
      OBSLOC_FIELD(random, random, v_max),
      OBSLOC_FIELD(random, random, period),
      OBSLOC_FIELD(nmpc, nmpc, horizon),
      OBSLOC_FIELD(nmpc, nmpc, dt),
      OBSLOC_FIELD(nmpc, nmpc, a_O),
      OBSLOC_FIELD(nmpc, nmpc, eps_O),
      OBSLOC_FIELD(nmpc, nmpc, w_O),
      OBSLOC_FIELD(nmpc, nmpc, observability_distance_power),
      OBSLOC_FIELD(nmpc, nmpc, swarm_observability_pairs),
      OBSLOC_FIELD(nmpc, nmpc, swarm_observability_form),
      OBSLOC_FIELD(nmpc, nmpc, swarm_observability_p),
      OBSLOC_FIELD(nmpc, nmpc, swarm_solver),
      OBSLOC_FIELD(nmpc, nmpc, w_U),
      OBSLOC_FIELD(nmpc, nmpc, w_C_follows_trace_P),
      OBSLOC_FIELD(nmpc, nmpc, x_lower),
      OBSLOC_FIELD(nmpc, nmpc, x_upper),
      OBSLOC_FIELD(nmpc, nmpc, saturate_above_trace_P),
      OBSLOC_FIELD(nmpc, nmpc, d_safe),
      OBSLOC_FIELD(nmpc, nmpc, v_min),
      OBSLOC_FIELD(nmpc, nmpc, v_max),
      OBSLOC_FIELD(nmpc, nmpc, p_min),
      OBSLOC_FIELD(nmpc, nmpc, p_max),
      OBSLOC_FIELD(nmpc, nmpc, dynamics_weight),
      OBSLOC_FIELD(nmpc, nmpc, d_safe_weight),
      OBSLOC_FIELD(nmpc, nmpc, swarm_safety_rate),
      OBSLOC_FIELD(nmpc, nmpc, position_bound_weight),
      OBSLOC_FIELD(nmpc, nmpc, max_iterations),
      OBSLOC_FIELD(nmpc, nmpc, max_solve_ms),
      OBSLOC_FIELD(nmpc, nmpc, initial_trust_region_radius),
      OBSLOC_FIELD(nmpc, nmpc, line_search_iterations),
      OBSLOC_FIELD(nmpc, nmpc, line_search_interpolation),
      OBSLOC_FIELD(nmpc, nmpc, warm_start_states),
      OBSLOC_FIELD(task, task, scenario),
      OBSLOC_FIELD(task, task, formation),
      OBSLOC_FIELD(task, task, w_C),
      OBSLOC_FIELD(task, task, circle_start),
      OBSLOC_FIELD(task, task, circle_radius),
      OBSLOC_FIELD(metrics, metrics, position_threshold),
      OBSLOC_FIELD(metrics, metrics, yaw_threshold),
      OBSLOC_FIELD(metrics, metrics, last_window),
  };
  return table;
}

#undef OBSLOC_FIELD

std::set<std::string> default_yaml_keys() {
  std::set<std::string> keys;
  for (const auto& section : YAML::Load(default_config_yaml()))
    for (const auto& kv : section.second)
      keys.insert(section.first.as<std::string>() + "." + kv.first.as<std::string>());
  return keys;
}

TEST(Defaults, EveryYamlKeyHasTheFieldOfItsName) {
  std::set<std::string> listed;
  for (const auto& [key, field] : fields()) listed.insert(key);
  const std::set<std::string> keys = default_yaml_keys();
  for (const auto& k : keys) EXPECT_TRUE(listed.count(k)) << k << ": add it to fields() above";
  for (const auto& k : listed) EXPECT_TRUE(keys.count(k)) << k << ": not in default.yaml";
}

// A struct initialiser written as a literal instead of obsloc::defaults::<section>::<key>, and
// then default.yaml edited (or the reverse), fails here: Config{} is what code gets without
// load_config (tests, benchmarks, a hand-made NmpcParams).
TEST(Defaults, ADefaultConstructedConfigIsTheDefaultYaml) {
  const Config built{};
  const Config loaded = load_config(std::nullopt).config;
  for (const auto& [key, field] : fields()) {
    EXPECT_EQ(field(built), field(loaded))
        << key << ": struct default " << text(field(built)) << ", default.yaml "
        << text(field(loaded));
  }
  // Not keys of their own: the simulator's step is trial.dt.
  EXPECT_EQ(built.sim.dt, loaded.sim.dt);
  EXPECT_EQ(built.sim.dt, loaded.trial.dt);
  EXPECT_EQ(built.trial.steps(), loaded.trial.steps());
}

// The fields hold the YAML's values in the YAML's units (seconds, 1/s, the choice's word);
// steps and per-step probabilities are derived where they are used.
TEST(Defaults, FieldsHoldTheYamlValueInItsUnit) {
  const Config c = load_config_text(
                       "faults:\n  dropout_burst_rate: 0.5\n  dropout_burst_duration: 0.4\n"
                       "  range_delay: 0.07\nestimator:\n  fusion_lag: 0.07\n"
                       "nmpc:\n  warm_start_states: roll_out\n  line_search_interpolation: cubic\n",
                       "test")
                       .config;
  EXPECT_EQ(c.sim.faults.dropout_burst_rate, 0.5);
  EXPECT_EQ(c.sim.faults.dropout_burst_duration, 0.4);
  EXPECT_EQ(c.sim.faults.range_delay, 0.07);
  EXPECT_EQ(c.estimator.fusion_lag, 0.07);
  EXPECT_EQ(c.nmpc.warm_start_states, "roll_out");
  EXPECT_EQ(c.nmpc.line_search_interpolation, "cubic");
}

}  // namespace
}  // namespace obsloc
