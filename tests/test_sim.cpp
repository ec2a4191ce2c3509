// Simulator, RNG, random baseline and metrics.
#include <gtest/gtest.h>

#include <cmath>

#include "obsloc/model/angles.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/sim/metrics.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {
namespace {

Config default_config() { return load_config(std::nullopt).config; }

Input some_command(int k) {
  Input u;
  u << std::sin(0.01 * k), std::cos(0.02 * k), 0.3 * std::sin(0.005 * k), 1.0, -0.5, 0.2;
  return u;
}

TEST(Simulator, SameSeedSameTrialBitForBit) {
  const Config c = default_config();
  Simulator a(c.sim, 99), b(c.sim, 99), other(c.sim, 100);
  EXPECT_EQ(a.relative_truth(), b.relative_truth());
  EXPECT_NE(a.relative_truth(), other.relative_truth());
  for (int k = 0; k < 500; ++k) {
    const Measurements ma = a.step(some_command(k)), mb = b.step(some_command(k));
    ASSERT_EQ(ma.velocities, mb.velocities);
    ASSERT_EQ(ma.range, mb.range);
    ASSERT_EQ(a.relative_truth(), b.relative_truth());
  }
}

// The world-frame truth, seen in i's frame, follows the relative model of eq. 1 (with
// yaw rates): integrating both must agree to first order in dt.
TEST(Simulator, RelativeTruthFollowsTheRelativeModel) {
  const Config c = default_config();
  Simulator sim(c.sim, 5);
  State x = sim.relative_truth();
  for (int k = 0; k < 1000; ++k) {
    const Input u = some_command(k);
    // The simulator flies the yaw after the translation (first order), like eq. 3 does.
    x = predict_state(x, u, c.trial.dt);
    sim.step(u);
  }
  Eigen::Vector3d e = x - sim.relative_truth();
  e[2] = wrap_angle(e[2]);
  EXPECT_LT(e.head<2>().norm(), 0.05);
  EXPECT_LT(std::abs(e[2]), 1e-9);
}

TEST(Simulator, NoiseHasTheConfiguredStandardDeviations) {
  const Config c = default_config();
  Simulator sim(c.sim, 8);
  const int n = 40000;
  double sv = 0.0, sr = 0.0, sd = 0.0;
  for (int k = 0; k < n; ++k) {
    const double d_before = sim.true_distance();
    (void)d_before;
    const Measurements m = sim.step(Input::Zero());  // hovering: the truth stays put
    sv += m.velocities[kVix] * m.velocities[kVix];
    sr += m.velocities[kRj] * m.velocities[kRj];
    sd += std::pow(m.range - sim.true_distance(), 2);
  }
  EXPECT_NEAR(std::sqrt(sv / n), c.sim.velocity_noise_std, 0.02 * c.sim.velocity_noise_std);
  EXPECT_NEAR(std::sqrt(sr / n), c.sim.yaw_rate_noise_std, 0.02 * c.sim.yaw_rate_noise_std);
  EXPECT_NEAR(std::sqrt(sd / n), c.sim.range_noise_std, 0.02 * c.sim.range_noise_std);
}

TEST(Simulator, InitialTruthIsDrawnInTheConfiguredBox) {
  const Config c = default_config();
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    Simulator sim(c.sim, seed);
    for (const Pose* p : {&sim.pose_i(), &sim.pose_j()}) {
      ASSERT_LE(std::abs(p->x), c.sim.init_position_half_width);
      ASSERT_LE(std::abs(p->y), c.sim.init_position_half_width);
      ASSERT_LE(std::abs(p->yaw), c.sim.init_yaw_half_width);
    }
  }
}

TEST(Simulator, RangePeriodThinsTheRanges) {
  Config c = default_config();
  c.sim.range_period_steps = 4;
  Simulator sim(c.sim, 1);
  int ranges = 0;
  for (int k = 0; k < 400; ++k) ranges += sim.step(Input::Zero()).has_range ? 1 : 0;
  EXPECT_EQ(ranges, 100);
}

TEST(RandomController, FollowsTheBaselinePattern) {
  const Config c = default_config();
  RandomController ctrl(c.random, c.trial.dt, 3);
  ControllerStatus status;
  std::vector<PlanarInput> per_second;
  for (int k = 0; k < 600; ++k) {
    ControllerInput in;
    in.step = k;
    const Input u = ctrl.command(in, status);
    EXPECT_EQ(u[kRi], 0.0);
    EXPECT_EQ(u[kRj], 0.0);
    EXPECT_LE(u.cwiseAbs().maxCoeff(), c.random.v_max);
    if (k % 100 == 0) {
      per_second.push_back(to_planar(u));
    } else {
      ASSERT_EQ(to_planar(u), per_second.back()) << "changed within a period at step " << k;
    }
  }
  // t = 0 and t = 1 draw; t = 2 flies back; t = 3 draws; t = 4 flies back.
  EXPECT_NE(per_second[1], per_second[0]);
  EXPECT_EQ(per_second[2], -per_second[1]);
  EXPECT_NE(per_second[3], per_second[2]);
  EXPECT_NE(per_second[3], -per_second[2]);
  EXPECT_EQ(per_second[4], -per_second[3]);
  EXPECT_EQ(per_second[5].cwiseAbs().maxCoeff() <= c.random.v_max, true);
}

TEST(RandomController, SkippedStepsStillFlyTheSameSequence) {
  const Config c = default_config();
  RandomController every(c.random, c.trial.dt, 9), sparse(c.random, c.trial.dt, 9);
  ControllerStatus status;
  std::vector<Input> expected;
  for (int k = 0; k <= 700; ++k) {
    ControllerInput in;
    in.step = k;
    expected.push_back(every.command(in, status));
  }
  for (int k : {0, 150, 320, 330, 699}) {  // misses the boundaries at 1 s, 3 s, 4 s, 5 s, 6 s
    ControllerInput in;
    in.step = k;
    EXPECT_EQ(sparse.command(in, status), expected[static_cast<std::size_t>(k)]) << "step " << k;
  }
}

TEST(Metrics, ConvergenceTimeIsAfterTheLastExcursion) {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> e;
  for (int k = 0; k <= 4000; ++k) {
    const double time = 0.01 * k;
    t.push_back(time);
    // x: decays below 0.5 at t = 3 s but spikes at 10 s; y: never above; psi: never converges.
    double ex = 2.0 * std::exp(-time / (3.0 / std::log(4.0)));
    if (k == 1000) ex = -0.6;
    e.emplace_back(ex, 0.1, k >= 3990 ? 0.3 : 0.0);
  }
  const TrialMetrics m = compute_metrics(t, e, MetricsParams{});
  ASSERT_TRUE(m.axis[0].t_conv.has_value());
  EXPECT_NEAR(*m.axis[0].t_conv, 10.01, 1e-9);
  ASSERT_TRUE(m.axis[1].t_conv.has_value());
  EXPECT_EQ(*m.axis[1].t_conv, 0.0);
  EXPECT_FALSE(m.axis[2].t_conv.has_value());
  EXPECT_FALSE(m.converged_all());
  EXPECT_NEAR(m.axis[1].rmse_last, 0.1, 1e-12);  // the last 5 s: samples 3501..4000
  EXPECT_NEAR(m.axis[2].rmse_last, std::sqrt(0.09 * 11 / 500.0), 1e-12);
}

TEST(Metrics, YawUsesItsOwnThresholdAndNanCountsAsAbove) {
  std::vector<double> t{0.0, 0.01, 0.02, 0.03};
  std::vector<Eigen::Vector3d> e{{0, 0, 0.3}, {0, 0, 0.2}, {std::nan(""), 0, 0.2}, {0, 0, 0.2}};
  const TrialMetrics m = compute_metrics(t, e, MetricsParams{});
  EXPECT_DOUBLE_EQ(*m.axis[2].t_conv, 0.01);
  EXPECT_DOUBLE_EQ(*m.axis[0].t_conv, 0.03);
}

}  // namespace
}  // namespace obsloc
