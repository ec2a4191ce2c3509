// The bias-augmented EKF: with no bias uncertainty it is the paper's filter; on biased
// odometry it estimates what the biases add to the relative motion; in closed loop it keeps
// converging under biases that stop the three-state filter.
#include <gtest/gtest.h>

#include <cmath>

#include "fixed_seed_trials.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/estimation/bias_ekf.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

Config config_of(const std::string& yaml) { return load_config_text(yaml, "bias.yaml").config; }

// The random baseline's exciting motion over one trial's sensors.
struct RandomFlight {
  Simulator sim;
  RandomController controller;
  RandomFlight(const Config& c, std::uint64_t seed)
      : sim(c.sim, seed), controller(c.random, c.trial.dt, seed) {}
  Measurements step(int k) {
    ControllerStatus status;
    ControllerInput in;
    in.step = k;
    return sim.step(controller.command(in, status));
  }
};

TEST(BiasEkf, WithoutBiasUncertaintyItIsThePaperFilter) {
  const Config c = load_config(std::nullopt).config;
  EkfParams p = c.ekf;
  p.bias_velocity_std = p.bias_yaw_rate_std = 0.0;
  p.bias_velocity_walk_std = p.bias_yaw_rate_walk_std = 0.0;
  RelativeEkf plain(p);
  BiasAugmentedEkf augmented(p);
  RandomFlight flight(c, 7);
  const State x0 = flight.sim.relative_truth() + State(0.5, -0.5, 0.1);
  const Covariance P0 = Eigen::Vector3d(1.0, 1.0, 0.05).asDiagonal();
  plain.reset(x0, P0);
  augmented.reset(x0, P0);
  for (int k = 0; k < 3000; ++k) {
    const Measurements m = flight.step(k);
    plain.predict(m.velocities, c.trial.dt);
    augmented.predict(m.velocities, c.trial.dt);
    const MeasurementUpdate a = plain.update(range_measurement(m.range, 0.0, plain.params())), b = augmented.update(range_measurement(m.range, 0.0, augmented.params()));
    ASSERT_NEAR(a.innovation, b.innovation, 1e-9) << k;  // round-off only
  }
  EXPECT_LT((plain.state() - augmented.state()).norm(), 1e-9);
  EXPECT_LT((plain.covariance() - augmented.covariance()).norm(), 1e-12);
  EXPECT_EQ(augmented.bias(), Eigen::Vector3d::Zero());
}

// Biased odometry (0.2 m/s per axis, opposite on the robots, 0.02 rad/s on j's yaw rate),
// the random baseline's exciting motion, a filter started at the truth: after 60 s its bias
// estimate is what the biases add to xdot, b = [b_i,xy - R(psi) b_j,xy, -(b_rj - b_ri)],
// and its position error is smaller than the three-state filter's on every seed.
TEST(BiasEkf, EstimatesWhatTheOdometryBiasesAddToTheRelativeMotion) {
  const Config c = config_of(
      "faults:\n  velocity_bias_i: [0.2, -0.2, 0.0]\n  velocity_bias_j: [-0.2, 0.2, 0.02]\n");
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    RandomFlight flight(c, seed);
    const Simulator& sim = flight.sim;
    RelativeEkf plain(c.ekf);
    BiasAugmentedEkf augmented(c.ekf);
    const Covariance P0 = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
    plain.reset(sim.relative_truth(), P0);
    augmented.reset(sim.relative_truth(), P0);
    double sq_plain = 0.0, sq_augmented = 0.0;
    for (int k = 0; k < 6000; ++k) {
      const Measurements m = flight.step(k);
      plain.predict(m.velocities, c.trial.dt);
      augmented.predict(m.velocities, c.trial.dt);
      plain.update(range_measurement(m.range, 0.0, plain.params()));
      augmented.update(range_measurement(m.range, 0.0, augmented.params()));
      if (k >= 3000) {
        sq_plain += (plain.state() - sim.relative_truth()).head<2>().squaredNorm();
        sq_augmented += (augmented.state() - sim.relative_truth()).head<2>().squaredNorm();
      }
    }
    const double psi = sim.relative_truth()[2];
    const Eigen::Vector2d bi = c.sim.faults.velocity_bias_i.head<2>();
    const Eigen::Vector2d bj = c.sim.faults.velocity_bias_j.head<2>();
    const Eigen::Vector2d expected_xy =
        bi - (Eigen::Matrix2d() << std::cos(psi), -std::sin(psi), std::sin(psi), std::cos(psi)).finished() * bj;
    const double expected_psi = -(c.sim.faults.velocity_bias_j[2] - c.sim.faults.velocity_bias_i[2]);
    EXPECT_LT((augmented.bias().head<2>() - expected_xy).norm(), 0.1 * expected_xy.norm()) << "seed " << seed;
    EXPECT_NEAR(augmented.bias()[2], expected_psi, 0.005) << "seed " << seed;
    EXPECT_LT(sq_augmented, 0.5 * sq_plain) << "seed " << seed;
  }
}

// Closed loop, six fixed seeds of the random baseline under the 0.2-m/s biases: the
// three-state bank converges in at most 2 (measured: 1 of 30 in its campaign), the bank of
// bias-augmented filters in at least 5.
TEST(BiasEkf, TheBankWithBiasStatesConvergesUnderOdometryBiases) {
  const std::string faults =
      "faults:\n  velocity_bias_i: [0.2, -0.2, 0.0]\n  velocity_bias_j: [-0.2, 0.2, 0.02]\n";
  const LoadedConfig plain = load_config_text(faults, "plain.yaml");
  const LoadedConfig states = load_config_text(faults + "ekf:\n  bias_states: true\n", "states.yaml");
  const int converged_plain = converged_trials(fixed_seed_trials(plain, 6));
  const int converged_states = converged_trials(fixed_seed_trials(states, 6));
  EXPECT_LE(converged_plain, 2);
  EXPECT_GE(converged_states, 5);
}

}  // namespace
}  // namespace obsloc
