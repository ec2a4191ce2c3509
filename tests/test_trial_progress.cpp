// A trial's progress callback (TrialSpec::progress, what `obsloc sim` prints on long runs):
// called every kProgressSteps steps and once at the end, with results unchanged.
#include <gtest/gtest.h>

#include <cstdint>
#include <utility>
#include <vector>

#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {

using Calls = std::vector<std::pair<std::int64_t, std::int64_t>>;

Calls expected_calls(std::int64_t steps) {
  Calls c;
  for (std::int64_t k = kProgressSteps; k < steps; k += kProgressSteps) c.emplace_back(k, steps);
  c.emplace_back(steps, steps);
  return c;
}

TEST(TrialProgress, ThePairTrialReportsEveryThousandStepsAndTheEndWithResultsUnchanged) {
  const LoadedConfig cfg = load_config_text("trial:\n  duration: 25.05\n", "test");
  TrialSpec spec;
  spec.seed = 3;
  const TrialResult quiet = run_trial(cfg, spec);
  Calls calls;
  spec.progress = [&](std::int64_t done, std::int64_t steps) { calls.emplace_back(done, steps); };
  const TrialResult loud = run_trial(cfg, spec);
  EXPECT_EQ(calls, expected_calls(2505));
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(quiet.metrics.axis[a].t_conv, loud.metrics.axis[a].t_conv);
    EXPECT_EQ(quiet.metrics.axis[a].rmse_last, loud.metrics.axis[a].rmse_last);
  }
}

TEST(TrialProgress, TheSwarmTrialReportsTheSameWay) {
  const LoadedConfig cfg = load_config_text("trial:\n  duration: 20.0\nsim:\n  robots: 3\n", "test");
  TrialSpec spec;
  Calls calls;
  spec.progress = [&](std::int64_t done, std::int64_t steps) { calls.emplace_back(done, steps); };
  run_swarm_trial(cfg, spec);
  EXPECT_EQ(calls, expected_calls(2000));
}

}  // namespace
}  // namespace obsloc
