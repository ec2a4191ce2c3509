// The measurement types the EKF update takes (eq. 4): the range of eq. 2 and a bearing, their
// Jacobians, the bearing's wrapped innovation, and a second type fused through the same
// interface.
#include <gtest/gtest.h>

#include <cmath>

#include "obsloc/control/random_controller.hpp"
#include "obsloc/estimation/bearing_measurement.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/ekf_bank.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/model/rng.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {
namespace {

// H against central differences of h at x.
void expect_jacobian_matches(const Measurement& z, const State& x, const char* what) {
  const Eigen::RowVector3d H = z.jacobian(x);
  for (int i = 0; i < 3; ++i) {
    const double h = 1e-6;
    State xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double num = (z.predict(xp) - z.predict(xm)) / (2 * h);
    EXPECT_NEAR(H[i], num, 1e-6 * std::max(1.0, std::abs(num))) << what << " d/dx" << i;
  }
}

TEST(Measurements, JacobiansMatchNumericDifferentiation) {
  Rng rng(7);
  for (int t = 0; t < 50; ++t) {
    const State x(rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-3, 3));
    expect_jacobian_matches(RangeMeasurement(1.0, rng.uniform(-1, 1), 0.1), x, "range");
    expect_jacobian_matches(BearingMeasurement(0.3, 0.05), x, "bearing");
  }
}

TEST(Measurements, RangeCarriesItsCircleAndTheConfiguredNoiseAndGate) {
  EkfParams p;
  p.range_std = 0.2;
  p.gating = true;
  p.gate_chi2 = 6.63;
  const RangeMeasurement z = range_measurement(3.0, 0.5, p);
  EXPECT_DOUBLE_EQ(z.variance(), 0.04);
  EXPECT_TRUE(z.gate().on);
  EXPECT_DOUBLE_EQ(z.gate().chi2, 6.63);
  ASSERT_TRUE(z.circle().has_value());
  EXPECT_DOUBLE_EQ(z.circle()->range, 3.0);
  EXPECT_DOUBLE_EQ(z.circle()->dh, 0.5);
  EXPECT_FALSE(BearingMeasurement(0.1, 0.05).circle().has_value());
}

TEST(Measurements, BearingInnovationIsWrapped) {
  const BearingMeasurement z(3.1, 0.05);
  EXPECT_NEAR(z.innovation(-3.1), 3.1 + 3.1 - 2 * kPi, 1e-12);
  EXPECT_NEAR(z.innovation(3.0), 0.1, 1e-12);
  EXPECT_TRUE(BearingMeasurement(0.0, 0.05).jacobian(State::Zero()).isZero());
}

// A bank starts on a range circle: a bearing before the first range is not fused.
TEST(Measurements, BankWaitsForARangeToStart) {
  const Config c = load_config(std::nullopt).config;
  EkfBank bank(c.estimator, c.ekf);
  EXPECT_FALSE(bank.update(BearingMeasurement(0.5, 0.05)).used);
  EXPECT_EQ(bank.hypotheses(), 1);
  bank.update(range_measurement(2.0, 0.0, c.ekf));
  EXPECT_GT(bank.hypotheses(), 1);
}

// The second type through the same update: with a bearing as well as the range, the EKF
// started on the mirror image of the truth (which one range alone cannot tell from it until
// the motion does) is less than half as far from the truth after 3 s, on every seed.
TEST(Measurements, ABearingFusedByTheSameUpdateResolvesTheMirrorFaster) {
  Config c = load_config(std::nullopt).config;
  c.sim.velocity_noise_std = c.sim.yaw_rate_noise_std = c.sim.range_noise_std = 0.0;
  for (std::uint64_t seed : {1, 2, 3, 4, 5}) {
    Simulator sim(c.sim, seed);
    RandomController controller(c.random, c.trial.dt, seed);
    RelativeEkf range_only(c.ekf), with_bearing(c.ekf);
    const State truth0 = sim.relative_truth();
    const State mirror(truth0[0], -truth0[1], wrap_angle(-truth0[2]));
    const Covariance P0 = Eigen::Vector3d(1.0, 1.0, 0.5).asDiagonal();
    range_only.reset(mirror, P0);
    with_bearing.reset(mirror, P0);
    for (int k = 0; k < 300; ++k) {
      ControllerStatus status;
      ControllerInput in;
      in.step = k;
      const Measurements m = sim.step(controller.command(in, status));
      const State truth = sim.relative_truth();
      for (RelativeEkf* f : {&range_only, &with_bearing}) {
        f->predict(m.velocities, c.trial.dt);
        f->update(range_measurement(m.range, m.height_j - m.height_i, c.ekf));
      }
      with_bearing.update(BearingMeasurement(std::atan2(truth[1], truth[0]), 0.05));
    }
    const State truth = sim.relative_truth();
    const double e_range = (range_only.state() - truth).head<2>().norm();
    const double e_bearing = (with_bearing.state() - truth).head<2>().norm();
    EXPECT_LT(e_bearing, 0.5 * e_range) << "seed " << seed;
  }
}

}  // namespace
}  // namespace obsloc
