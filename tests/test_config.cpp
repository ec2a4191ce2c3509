// The embedded default and validation of user configuration files.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include "config_error.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {

using ::testing::HasSubstr;

TEST(Config, DefaultIsThePapersSetUp) {
  const Config c = load_config(std::nullopt).config;
  EXPECT_EQ(c.trial.dt, 0.01);
  EXPECT_EQ(c.trial.steps(), 4000);
  EXPECT_EQ(c.ekf.P0_diag, Eigen::Vector3d(10.0, 10.0, 0.1));
  EXPECT_EQ(c.ekf.initial_state, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.sim.velocity_noise_std, 0.25);
  EXPECT_EQ(c.sim.yaw_rate_noise_std, 0.01);
  EXPECT_EQ(c.sim.range_noise_std, 0.1);
  EXPECT_EQ(c.ekf.range_std, 0.1);
  EXPECT_EQ(c.nmpc.horizon, 50);
  EXPECT_EQ(c.nmpc.dt, 0.02);
  EXPECT_EQ(c.nmpc.a_O, 0.021);
  EXPECT_EQ(c.nmpc.eps_O, 0.001);
  EXPECT_EQ(c.nmpc.w_O, 1.0);
  EXPECT_EQ(c.nmpc.x_lower, Eigen::Vector3d(-4, -4, -15));
  EXPECT_EQ(c.nmpc.x_upper, Eigen::Vector3d(4, 4, 15));
  EXPECT_EQ(c.nmpc.d_safe, 0.1);
  EXPECT_EQ(c.nmpc.v_min, -2.0);
  EXPECT_EQ(c.nmpc.v_max, 2.0);
  EXPECT_EQ(c.nmpc.p_min, -4.0);
  EXPECT_EQ(c.nmpc.p_max, 4.0);
  EXPECT_EQ(c.random.v_max, 2.0);
  EXPECT_EQ(c.random.period, 1.0);
  EXPECT_EQ(c.task.scenario, "localize");
  EXPECT_EQ(c.task.w_C, 2.0);
  EXPECT_EQ(c.task.formation, Eigen::Vector2d(1.0, 1.0));
  EXPECT_EQ(c.metrics.position_threshold, 0.5);
  EXPECT_EQ(c.metrics.last_window, 5.0);
  EXPECT_THAT(default_config_yaml(), HasSubstr("STANDARD DEVIATION"));
}

TEST(Config, FileOverridesOnlyWhatItNames) {
  const LoadedConfig l = load_config_text("nmpc:\n  horizon: 25\nsim:\n  range_noise_std: 0.2\n", "u.yaml");
  EXPECT_EQ(l.config.nmpc.horizon, 25);
  EXPECT_EQ(l.config.sim.range_noise_std, 0.2);
  EXPECT_EQ(l.config.nmpc.dt, 0.02);
  EXPECT_THAT(l.yaml, HasSubstr("horizon: 25"));
  // The merged YAML reloads to the same configuration.
  const LoadedConfig again = load_config_text(l.yaml, "merged.yaml");
  EXPECT_EQ(again.yaml, l.yaml);
}

TEST(Config, UnknownKeyNamesFileLineAndKey) {
  const std::string e = error_of("nmpc:\n  horizon: 25\n  horizn: 30\n");
  EXPECT_THAT(e, HasSubstr("user.yaml:3"));
  EXPECT_THAT(e, HasSubstr("'nmpc.horizn'"));
  EXPECT_THAT(error_of("nmpcc:\n  horizon: 25\n"), HasSubstr("unknown key 'nmpcc'"));
}

TEST(Config, WrongTypesAreErrors) {
  EXPECT_THAT(error_of("nmpc:\n  horizon: fifty\n"), HasSubstr("'nmpc.horizon'"));
  EXPECT_THAT(error_of("nmpc:\n  horizon: fifty\n"), HasSubstr("fifty"));
  EXPECT_THAT(error_of("ekf:\n  gating: maybe\n"), HasSubstr("true or false"));
  EXPECT_THAT(error_of("ekf:\n  P0_diag: [1, 2]\n"), HasSubstr("list of 3"));
  EXPECT_THAT(error_of("ekf: 3\n"), HasSubstr("expected a mapping"));
}

TEST(Config, NonFiniteAndOutOfRangeValuesAreErrors) {
  EXPECT_THAT(error_of("sim:\n  range_noise_std: .nan\n"), HasSubstr("not a finite number"));
  EXPECT_THAT(error_of("sim:\n  range_noise_std: .inf\n"), HasSubstr("sim.range_noise_std"));
  const std::string neg = error_of("\nsim:\n  range_noise_std: -0.1\n");
  EXPECT_THAT(neg, HasSubstr("user.yaml:3"));
  EXPECT_THAT(neg, HasSubstr("-0.1"));
  EXPECT_THAT(error_of("nmpc:\n  horizon: 2.5\n"), HasSubstr("whole number"));
  EXPECT_THAT(error_of("nmpc:\n  v_min: 3.0\n"), HasSubstr("v_max"));
  EXPECT_THAT(error_of("task:\n  scenario: circle\n"), HasSubstr("localize, formation"));
  EXPECT_THAT(error_of("ekf:\n  P0_diag: [1, 0, 1]\n"), HasSubstr("P0_diag"));
}

TEST(Config, EmptyOrNotYamlFilesAreErrors) {
  EXPECT_THAT(error_of(""), HasSubstr("empty"));
  EXPECT_THAT(error_of("# only a comment\n"), HasSubstr("no settings"));
  EXPECT_THAT(error_of("nmpc: [1, 2\n"), HasSubstr("not valid YAML"));
  EXPECT_THAT(error_of("just words\n"), HasSubstr("expected a mapping"));
}

TEST(Config, MissingFileIsAnError) {
  EXPECT_THROW(load_config(std::string("/nonexistent/obsloc.yaml")), ConfigError);
}

TEST(Config, OverridesFromTheCommandLineAreValidatedToo) {
  const LoadedConfig l = load_config_text(std::nullopt, "default", {{"task.scenario", "formation", "--scenario"}});
  EXPECT_EQ(l.config.task.scenario, "formation");
  try {
    load_config_text(std::nullopt, "default", {{"trial.duration", "-3", "--duration"}});
    FAIL() << "negative duration accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--duration"));
  }
}

}  // namespace
}  // namespace obsloc
