// The delayed fusion horizon: time-stamped late measurements are fused at their own time,
// exactly as an undelayed filter fuses them lag steps earlier; the estimate of now is that
// filter predicted to now; late and impossible measurements are counted or refused; lag 0
// is the estimator fused on arrival; in closed loop it turns 200-ms delays from lost trials
// into converged ones.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "fixed_seed_trials.hpp"
#include "obsloc/model/steps.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/estimation/fusion_horizon.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

using ::testing::HasSubstr;

Config config_of(const std::string& yaml) { return load_config_text(yaml, "fusion.yaml").config; }

Input command_at(int k) {
  Input u;
  u << std::sin(0.011 * k), std::cos(0.017 * k), 0.2 * std::sin(0.004 * k), -0.8, 0.6 * std::sin(0.02 * k), 0.1;
  return u;
}

// Flies one trial's sensors and feeds every step to `fusion`; returns the measurements.
std::vector<Measurements> run(const Config& c, FusionHorizon& fusion, int steps,
                              std::vector<State>* estimates = nullptr) {
  Simulator sim(c.sim, 5);
  std::vector<Measurements> out;
  for (int k = 0; k < steps; ++k) {
    out.push_back(sim.step(command_at(k)));
    fusion.step(k + 1, out.back(), command_at(k));
    if (estimates) estimates->push_back(fusion.state());
  }
  return out;
}

FusionHorizon make(const Config& c) {
  return FusionHorizon(make_estimator(c.estimator, c.ekf), c.ekf, whole_steps(c.estimator.fusion_lag, c.trial.dt),
                       c.trial.dt);
}

TEST(FusionHorizon, DelayFaultsStampWhenEachPartWasMeasured) {
  const Config c = config_of("faults:\n  range_delay: 0.05\n  odometry_delay: 0.03\n");
  Simulator sim(c.sim, 5);
  for (int k = 0; k < 200; ++k) {
    const Measurements m = sim.step(command_at(k));
    const std::int64_t now = k + 1;
    ASSERT_EQ(m.velocities_step, now > 3 ? now - 3 : 0) << k;  // 0: none arrived yet
    if (now > 5) {
      ASSERT_TRUE(m.has_range) << k;
      ASSERT_EQ(m.range_step, now - 5) << k;
    } else {
      ASSERT_FALSE(m.has_range) << k;
    }
  }
}

TEST(FusionHorizon, FusesLateMeasurementsExactlyAsAnUndelayedFilterLagStepsEarlier) {
  // Range delay 7 steps, odometry 4, a range every 3 steps, lag 7: the filter at its horizon
  // must equal, bit for bit, the undelayed estimator fused on arrival 7 steps earlier.
  const Config delayed = config_of(
      "sim:\n  range_period_steps: 3\nfaults:\n  range_delay: 0.07\n  odometry_delay: 0.04\n"
      "estimator:\n  fusion_lag: 0.07\n");
  const Config clean = config_of("sim:\n  range_period_steps: 3\n");
  ASSERT_EQ(whole_steps(delayed.estimator.fusion_lag, delayed.trial.dt), 7);
  FusionHorizon lagged = make(delayed), direct = make(clean);
  Simulator sim_l(delayed.sim, 5), sim_d(clean.sim, 5);
  std::vector<State> direct_states;
  std::vector<Covariance> direct_covs;
  int compared = 0;
  for (int k = 0; k < 1500; ++k) {
    lagged.step(k + 1, sim_l.step(command_at(k)), command_at(k));
    direct.step(k + 1, sim_d.step(command_at(k)), command_at(k));
    direct_states.push_back(direct.state());
    direct_covs.push_back(direct.covariance());
    ASSERT_EQ(lagged.horizon(), std::max(0, k + 1 - 7));
    if (lagged.horizon() > 0) {
      ASSERT_EQ(lagged.filter().state(), direct_states[lagged.horizon() - 1]) << k;
      ASSERT_EQ(lagged.filter().covariance(), direct_covs[lagged.horizon() - 1]) << k;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 1500 - 7);
  EXPECT_EQ(lagged.stats().late_ranges, 0);
  EXPECT_EQ(lagged.stats().late_velocities, 0);
  EXPECT_EQ(lagged.stats().steps_on_command, 0);
  // And the estimate it gives for now tracks the truth as the undelayed one does.
  EXPECT_LT((lagged.state() - sim_l.relative_truth()).head<2>().norm(), 0.5);
}

TEST(FusionHorizon, TheEstimateOfNowIsTheHorizonPredictedWithWhatHasArrived) {
  // Odometry 2 steps late, lag 5: for the last 5 steps the velocities of the first 3 have
  // arrived, the last 2 are predicted on the command. Rebuild that prediction by hand.
  const Config c = config_of("faults:\n  odometry_delay: 0.02\nestimator:\n  fusion_lag: 0.05\n");
  FusionHorizon fusion = make(c);
  const std::vector<Measurements> m = run(c, fusion, 400);
  RelativeEkf by_hand(c.ekf);
  by_hand.reset(fusion.filter().state(), fusion.filter().covariance());
  const int now = 400;
  for (int s = now - 4; s <= now; ++s) {  // steps horizon + 1 .. now
    // The velocities of step s arrived at step s + 2 (m[s + 1]), if that is <= now.
    const bool arrived = s + 2 <= now;
    by_hand.predict(arrived ? m[static_cast<std::size_t>(s + 1)].velocities : command_at(s - 1), c.trial.dt);
  }
  EXPECT_EQ(fusion.state(), by_hand.state());
  EXPECT_EQ(fusion.covariance(), by_hand.covariance());
  EXPECT_GT(fusion.covariance().trace(), fusion.filter().covariance().trace());  // predicted: grows
}

TEST(FusionHorizon, MeasurementsLaterThanTheLagAreCountedNotFused) {
  // Delays 6 steps, lag 4: every range and every velocity comes after its step was fused.
  const Config c = config_of(
      "faults:\n  range_delay: 0.06\n  odometry_delay: 0.06\nestimator:\n  fusion_lag: 0.04\n");
  FusionHorizon fusion = make(c);
  run(c, fusion, 300);
  EXPECT_EQ(fusion.stats().late_ranges, 300 - 6);
  EXPECT_EQ(fusion.stats().late_velocities, 300 - 6);
  EXPECT_EQ(fusion.stats().steps_on_command, 300 - 4);
  EXPECT_TRUE(fusion.state().allFinite());
}

TEST(FusionHorizon, LagZeroIsTheEstimatorFusedOnArrival) {
  const Config c = config_of("faults:\n  range_delay: 0.05\n  odometry_delay: 0.02\n");
  ASSERT_EQ(c.estimator.fusion_lag, 0.0);
  FusionHorizon fusion = make(c);
  const auto plain = make_estimator(c.estimator, c.ekf);
  Simulator sim(c.sim, 5);
  for (int k = 0; k < 500; ++k) {
    const Measurements m = sim.step(command_at(k));
    const MeasurementUpdate a = fusion.step(k + 1, m, command_at(k));
    plain->predict(m.velocities, c.trial.dt);  // the delayed zeros and ranges, as current
    const MeasurementUpdate b = m.has_range ? plain->update(range_measurement(m.range, m.height_j - m.height_i, c.ekf)) : MeasurementUpdate{};
    ASSERT_EQ(a.used, b.used) << k;
    ASSERT_EQ(fusion.state(), plain->state()) << k;
    ASSERT_EQ(fusion.covariance(), plain->covariance()) << k;
  }
}

TEST(FusionHorizon, RefusesStepsOutOfOrderStampsFromTheFutureAndANegativeLag) {
  const Config c = config_of("estimator:\n  fusion_lag: 0.03\n");
  FusionHorizon fusion = make(c);
  Measurements m;
  m.velocities = Input::Zero();
  m.velocities_step = 1;
  fusion.step(1, m, Input::Zero());
  try {
    fusion.step(3, m, Input::Zero());
    FAIL() << "a skipped step was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("step 3 after step 1"));
  }
  m.has_range = true;
  m.range = 2.0;
  m.range_step = 5;
  try {
    fusion.step(2, m, Input::Zero());
    FAIL() << "a range stamped in the future was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("range stamped step 5 arrived at step 2"));
  }
  EXPECT_THROW(FusionHorizon(make_estimator(c.estimator, c.ekf), c.ekf, -1, 0.01),
               std::invalid_argument);
  try {
    config_of("estimator:\n  fusion_lag: 0.015\n");
    FAIL() << "half a step of lag was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("estimator.fusion_lag"));
    EXPECT_THAT(e.what(), HasSubstr("whole number of steps"));
  }
}

// Closed loop, six fixed seeds of the random baseline, 200-ms delays: fused as current, at
// most 3 of 6 trials converge on every axis (measured: 1/6 range delay, 3/6 odometry delay);
// on a 200-ms fusion horizon at least 5 of 6 (measured: 6/6 both).
TEST(FusionHorizon, TwoHundredMillisecondDelaysConvergeOnAFusionHorizon) {
  for (const char* which : {"range_delay", "odometry_delay"}) {
    const std::string faults = std::string("faults:\n  ") + which + ": 0.2\n";
    const LoadedConfig as_current = load_config_text(faults, "delay.yaml");
    const LoadedConfig fused = load_config_text(faults + "estimator:\n  fusion_lag: 0.2\n", "fused.yaml");
    const int converged_current = converged_trials(fixed_seed_trials(as_current, 6));
    const int converged_fused = converged_trials(fixed_seed_trials(fused, 6));
    EXPECT_LE(converged_current, 3) << which;
    EXPECT_GE(converged_fused, 5) << which;
  }
}

}  // namespace
}  // namespace obsloc
