// Bad configuration files (issue 7): every problem is a ConfigError naming the file, the
// line, the key and the value, on one line; nothing is silently accepted.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <filesystem>
#include <fstream>

#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string error_of(const std::string& text) {
  try {
    load_config_text(text, "u.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("NOT A ConfigError: ") + e.what();
  }
  return "";
}

struct Case {
  std::string text;
  std::vector<std::string> expect;
};

void expect_all(const std::vector<Case>& cases) {
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    ASSERT_FALSE(e.empty()) << "accepted:\n" << c.text;
    EXPECT_THAT(e, Not(HasSubstr("NOT A ConfigError"))) << c.text;
    EXPECT_EQ(e.find('\n'), std::string::npos) << "not one line: " << e;
    for (const auto& x : c.expect) EXPECT_THAT(e, HasSubstr(x)) << "for:\n" << c.text;
  }
}

TEST(BadInputConfig, NonFiniteValuesNameFileLineKeyAndValue) {
  expect_all({
      {"sim:\n  range_noise_std: .nan\n", {"u.yaml:2:", "key 'sim.range_noise_std'", "value '.nan'", "not a finite number"}},
      {"nmpc:\n  horizon: .inf\n", {"u.yaml:2:", "key 'nmpc.horizon'", "value '.inf'", "not a finite number"}},
      {"nmpc:\n  dt: -.inf\n", {"u.yaml:2:", "'nmpc.dt'", "'-.inf'"}},
      {"ekf:\n  P0_diag: [1, .nan, 1]\n", {"u.yaml:2:", "'ekf.P0_diag'", "entry [1] = '.nan', not a finite number"}},
      {"ekf:\n  initial_state: [0, 0, 1e6]\n", {"u.yaml:2:", "'ekf.initial_state'", "entry [2] = '1e6', outside"}},
      {"nmpc:\n  horizon: 1e400\n", {"u.yaml:2:", "'nmpc.horizon'", "'1e400' is not a number"}},
  });
}

TEST(BadInputConfig, WrongTypesAndShapes) {
  expect_all({
      {"nmpc:\n  horizon: \"fifty\"\n", {"u.yaml:2:", "'nmpc.horizon'", "'fifty' is not a number"}},
      {"nmpc:\n  horizon: 0x20\n", {"u.yaml:2:", "'0x20' is not a number"}},
      {"nmpc:\n  horizon:\n", {"u.yaml:2:", "'nmpc.horizon'", "expected a number"}},
      {"nmpc:\n  horizon: [50]\n", {"u.yaml:2:", "'nmpc.horizon'", "expected a number, got [50]"}},
      {"ekf:\n  gating: 1\n", {"u.yaml:2:", "'ekf.gating'", "'1' is not true or false"}},
      {"ekf:\n  P0_diag: 3\n", {"u.yaml:2:", "'ekf.P0_diag'", "list of 3 numbers, got 3"}},
      {"ekf:\n  P0_diag: [1, x, 1]\n", {"u.yaml:2:", "'ekf.P0_diag[1]'", "'x' is not a number"}},
      {"task:\n  scenario: 5\n", {"u.yaml:2:", "'task.scenario'", "'5' is not one of: localize, formation"}},
      {"nmpc:\n  line_search_interpolation: linear\n", {"u.yaml:2:", "'nmpc.line_search_interpolation'", "'linear' is not one of: cubic, quadratic"}},
      {"nmpc:\n  swarm_observability_form: min\n", {"u.yaml:2:", "'nmpc.swarm_observability_form'", "'min' is not one of: sum, soft_min"}},
      {"nmpc:\n  swarm_solver: sparse\n", {"u.yaml:2:", "'nmpc.swarm_solver'", "'sparse' is not one of: stagewise, ceres"}},
      {"sim:\n  robots: 3\nnmpc:\n  line_search_interpolation: cubic\n", {"u.yaml:4:", "'nmpc.line_search_interpolation'", "quadratically only"}},
      {"nmpc:\n  swarm_observability_pairs: every\n", {"u.yaml:2:", "'nmpc.swarm_observability_pairs'", "'every' is not one of: star, all"}},
      {"nmpc:\n  warm_start_states: rollout\n", {"u.yaml:2:", "'nmpc.warm_start_states'", "'rollout' is not one of: shift, roll_out"}},
      {"nmpc: 50\n", {"u.yaml:1:", "'nmpc'", "expected a mapping of keys, got 50"}},
  });
}

TEST(BadInputConfig, UnknownRepeatedAndNonNameKeys) {
  expect_all({
      {"nmpc:\n  horizon: 25\n  horizon: 30\n", {"u.yaml:3:", "key 'nmpc.horizon' is given twice", "first at u.yaml:2"}},
      {"sim:\n  height_i: 1\nsim:\n  height_j: 2\n", {"u.yaml:3:", "key 'sim' is given twice"}},
      {"[a, b]: 1\n", {"u.yaml:1:", "a key must be a name, got [a, b]"}},
      {"nmpc:\n  ? {x: 1}\n  : 2\n", {"u.yaml:2:", "a key must be a name"}},
      {"nmpc:\n  Horizon: 25\n", {"u.yaml:2:", "unknown key 'nmpc.Horizon'", "known here:", "horizon"}},
      {"trial:\n  dt: 0.01\n  faults: {}\n", {"u.yaml:3:", "unknown key 'trial.faults'"}},
  });
}

TEST(BadInputConfig, OutOfRangeAndInconsistentValues) {
  expect_all({
      {"nmpc:\n  horizon: 1\n", {"u.yaml:2:", "'nmpc.horizon'", "'1' is outside [2, 2000]"}},
      {"nmpc:\n  horizon: 5000\n", {"u.yaml:2:", "'5000' is outside"}},
      {"nmpc:\n  line_search_iterations: -1\n", {"u.yaml:2:", "'nmpc.line_search_iterations'", "'-1' is outside [0, 1000]"}},
      {"trial:\n  dt: 0\n", {"u.yaml:2:", "'trial.dt'", "'0' must be > 0"}},
      {"trial:\n  duration: 0.001\n", {"u.yaml:2:", "'trial.duration'", "value '0.001' is shorter than one step (trial.dt = 0.01 s)"}},
      // issue 20, item 3: a 0-step trial, a vector::reserve / bad_alloc, hours without progress
      {"trial:\n  dt: 1.0e-300\n", {"u.yaml:2:", "'trial.dt'", "value '1.0e-300' is below 0.0001 s, the shortest step"}},
      {"trial:\n  dt: 1.0e-8\n", {"u.yaml:2:", "'trial.dt'", "'1.0e-8' is below 0.0001 s"}},
      {"trial:\n  dt: 0.0001\n  duration: 1001\n", {"u.yaml:3:", "'trial.duration'", "value '1001' is 10010000 steps of trial.dt = 0.0001 s, more than 10000000"}},
      {"trial:\n  duration: 100000.5\n", {"u.yaml:2:", "'trial.duration'", "10000050 steps of trial.dt = 0.01 s"}},
      {"estimator:\n  bearings: 3.5\n", {"u.yaml:2:", "'estimator.bearings'", "whole number"}},
      {"sim:\n  range_noise_std: -0.1\n", {"u.yaml:2:", "'-0.1' is outside [0, 10]"}},
      {"nmpc:\n  swarm_observability_p: 0.5\n", {"u.yaml:2:", "'nmpc.swarm_observability_p'", "'0.5' is outside [1, 64]"}},
      {"nmpc:\n  swarm_observability_p: .nan\n", {"u.yaml:2:", "'nmpc.swarm_observability_p'", "not a finite number"}},
      {"sim:\n  range_pairs: star\nnmpc:\n  swarm_observability_pairs: all\n", {"u.yaml:4:", "'nmpc.swarm_observability_pairs'", "value 'all'", "needs sim.range_pairs: all and estimator.swarm: joint (here star and joint)"}},
      {"estimator:\n  swarm: star\nnmpc:\n  swarm_observability_pairs: all\n", {"u.yaml:4:", "(here all and star)"}},
  });
}

TEST(BadInputConfig, TheStepBoundsThemselvesAreAccepted) {
  EXPECT_EQ(load_config_text("trial:\n  duration: 100000\n", "u.yaml").config.trial.steps(), 10'000'000);
  EXPECT_EQ(load_config_text("trial:\n  dt: 0.0001\n  duration: 1\n", "u.yaml").config.trial.steps(), 10'000);
}

TEST(BadInputConfig, EmptyGarbageAndNonMappingFiles) {
  std::string garbage = "\x89PNG\r\n\x1a\n";
  garbage += std::string("\0\0\0\rIHDR\0\0\x01\x00", 12);  // 12 bytes, NULs included
  std::string utf16 = "\xff\xfe";
  utf16 += std::string("n\0m\0p\0c\0:\0", 10);
  expect_all({
      {"", {"u.yaml: the file is empty"}},
      {"\n \n\t\n", {"u.yaml: the file is empty"}},
      {"# nothing\n---\n", {"u.yaml: holds no settings"}},
      {"- 1\n- 2\n", {"u.yaml:1:", "expected a mapping of sections", "got [1, 2]"}},
      {"just words\n", {"u.yaml:1:", "expected a mapping of sections", "got just words"}},
      {"nmpc: [1, 2\n", {"u.yaml:", "not valid YAML"}},
      {"nmpc:\n\thorizon: 20\n", {"u.yaml:2:", "not valid YAML"}},
      {garbage, {"u.yaml"}},
      {utf16, {"u.yaml"}},
      {std::string(300, 'x'), {"u.yaml:1:", "expected a mapping", "..."}},
  });
  // A very long scalar is cut in the message.
  EXPECT_LT(error_of(std::string(5000, 'x')).size(), 200u);
}

TEST(BadInputConfig, FileProblemsNameThePath) {
  const std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "obsloc_bad_cfg";
  std::filesystem::create_directories(dir);
  try {
    load_config((dir / "missing.yaml").string());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir / "missing.yaml").string() + ": cannot open"));
  }
  const auto bin = dir / "random.yaml";
  {
    std::ofstream out(bin, std::ios::binary);
    for (int k = 0; k < 4096; ++k) out.put(static_cast<char>((k * 7919 + 13) % 256));
  }
  try {
    load_config(bin.string());
    FAIL() << "binary garbage accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(bin.string()));
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
  }
}

TEST(BadInputConfig, OverrideErrorsNameTheOption) {
  try {
    load_config_text(std::nullopt, "default", {{"trial.duration", "nan", "--duration"}});
    FAIL() << "nan duration accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("--duration"));
    EXPECT_THAT(e.what(), HasSubstr("'nan'"));
  }
}

}  // namespace
}  // namespace obsloc
