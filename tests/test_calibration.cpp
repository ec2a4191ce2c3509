// Sensor calibration: what the range can see of gains and offsets (the Lie-derivative
// codistribution), the calibrating EKF's Jacobians and its calibration on faulty sensors, and
// the known calibration that undoes the fault model.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/SVD>

#include "config_error.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/estimation/calibrating_ekf.hpp"
#include "obsloc/estimation/ekf_bank.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/estimation/sensor_calibration.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/model/calibration_model.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/rng.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {
namespace {

using ::testing::HasSubstr;

Config config_of(const std::string& yaml) {
  return load_config_text(yaml, "calibration.yaml").config;
}

// --- observability ------------------------------------------------------------------------

// f and h of the calibrated model as functors of an N-state (N = 8, or 9 with a range
// scale c appended: measured = c d + b).
template <int N>
struct Dynamics {
  template <typename T>
  Eigen::Matrix<T, N, 1> operator()(const Eigen::Matrix<T, N, 1>& z, const Input& u) const {
    Eigen::Matrix<T, N, 1> out;
    out.template head<8>() = calibrated_dynamics(CalibratedState<T>(z.template head<8>()), u);
    for (int i = 8; i < N; ++i) out[i] = constant<T>(0.0);
    return out;
  }
};

template <int N>
struct RangeOf {
  double dh = 0.0;
  template <typename T>
  T operator()(const Eigen::Matrix<T, N, 1>& z) const {
    const T d = calibrated_range(CalibratedState<T>(z.template head<8>()), dh);
    if constexpr (N == 9) return z[8] * (d - z[kRangeOffset]) + z[kRangeOffset];
    return d;
  }
};

std::vector<Input> random_inputs(Rng& rng, int n, bool yaw_rates) {
  std::vector<Input> out;
  for (int k = 0; k < n; ++k) {
    Input u;
    for (int i = 0; i < 6; ++i) u[i] = rng.uniform(-1.0, 1.0);
    if (!yaw_rates) u[kRi] = u[kRj] = 0.0;
    out.push_back(u);
  }
  return out;
}

template <int N>
Eigen::VectorXd singular_values(const Eigen::Matrix<double, N, 1>& z, const std::vector<Input>& inputs,
                                double dh) {
  const auto O = observability_codistribution<N>(RangeOf<N>{dh}, Dynamics<N>{}, z, inputs);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(O);
  // N values, largest first: a codistribution of fewer than N rows has the rest at zero.
  Eigen::VectorXd s = Eigen::VectorXd::Zero(N);
  s.head(svd.singularValues().size()) = svd.singularValues() / svd.singularValues()[0];
  return s;
}

// Under motion that changes (three inputs, with yaw rates), the range sees every direction
// of z = [x, y, psi, k_i, k_j, g_i, g_j, b], at any pose and calibration drawn.
TEST(Calibration, TheRangeSeesThePoseTheGainsAndTheOffsetUnderChangingMotion) {
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix<double, 8, 1> z;
    z << rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-3, 3), rng.uniform(0.7, 1.3),
        rng.uniform(0.7, 1.3), rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5), rng.uniform(-1, 1);
    const Eigen::VectorXd s = singular_values<8>(z, random_inputs(rng, 3, true), 0.0);
    EXPECT_GT(s[7], 1e-6) << "trial " << trial << ": rank below 8";
  }
}

// Motion without yaw rates never shows the yaw-rate gains (they multiply zero), and one
// constant input is not enough for the speed gains: the check can fail.
TEST(Calibration, WithoutYawRatesOrWithOneInputSomethingIsUnobservable) {
  Rng rng(12);
  Eigen::Matrix<double, 8, 1> z;
  z << 2.0, -1.0, 0.7, 1.1, 0.9, 1.2, 0.8, 0.3;
  EXPECT_LT(singular_values<8>(z, random_inputs(rng, 3, false), 0.0)[7], 1e-12);
  // One input: h, L_a h and L_a L_a h, three rows for eight states.
  const std::vector<Input> one = random_inputs(rng, 1, true);
  EXPECT_LT(observability_codistribution<8>(RangeOf<8>{0.0}, Dynamics<8>{}, z, one).rows(), 8);
  EXPECT_LT(singular_values<8>(z, one, 0.0)[7], 1e-12);
}

// A range scale c is one direction too many at equal heights: x, y, k_i, k_j times a and c / a
// give the same ranges, so the null direction is [x, y, 0, k_i, k_j, 0, 0, 0, -c]. A height
// difference separates them (weakly).
TEST(Calibration, ARangeScaleAndACommonSpeedGainAreOneDirectionAtEqualHeights) {
  Rng rng(13);
  Eigen::Matrix<double, 9, 1> z;
  z << 2.0, -1.0, 0.7, 1.1, 0.9, 1.2, 0.8, 0.3, 1.05;
  const std::vector<Input> inputs = random_inputs(rng, 3, true);
  const auto O = observability_codistribution<9>(RangeOf<9>{0.0}, Dynamics<9>{}, z, inputs);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(O, Eigen::ComputeFullV);
  const Eigen::VectorXd s = svd.singularValues() / svd.singularValues()[0];
  EXPECT_LT(s[8], 1e-12);
  EXPECT_GT(s[7], 1e-6);  // only one
  Eigen::Matrix<double, 9, 1> scale;
  scale << z[0], z[1], 0.0, z[3], z[4], 0.0, 0.0, 0.0, -z[8];
  const Eigen::VectorXd null = svd.matrixV().col(8);
  EXPECT_NEAR(std::abs(null.dot(scale.normalized())), 1.0, 1e-9);
  EXPECT_GT(singular_values<9>(z, inputs, 0.5)[8], 1e-9);
}

// --- the calibrating EKF ------------------------------------------------------------------

// Its transition Jacobian (the gains' columns written by hand) against jets of
// calibrated_dynamics, A = I + df/dz dt, at gains away from 1: the prediction's covariance
// is A P A^T plus input noise on the pose block and the walk on the diagonal, so the
// pose-calibration block is that of A P A^T alone; and the mean is z + f dt.
TEST(Calibration, TheFiltersTransitionJacobianMatchesAutomaticDifferentiation) {
  const Config c = load_config(std::nullopt).config;
  Rng rng(14);
  using Jet = ceres::Jet<double, 8>;
  for (int trial = 0; trial < 10; ++trial) {
    CalibratedState<double> z;
    z << rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.7, 1.3),
        rng.uniform(0.7, 1.3), rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5), rng.uniform(-1, 1);
    Eigen::Matrix<double, 8, 8> L = Eigen::Matrix<double, 8, 8>::Zero();
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j <= i; ++j) L(i, j) = rng.uniform(-0.3, 0.3) + (i == j ? 0.5 : 0.0);
    const CalibratingEkf::Matrix P0 = L * L.transpose();
    CalibratingEkf ekf(c.ekf);
    ekf.reset(z, P0);
    const Input u = random_inputs(rng, 1, true)[0];
    const double dt = 0.01;
    ekf.predict(u, dt);
    const Eigen::Matrix<Jet, 8, 1> f = calibrated_dynamics(CalibratedState<Jet>(seed(z)), u);
    Eigen::Matrix<double, 8, 8> A = Eigen::Matrix<double, 8, 8>::Identity();
    Eigen::Matrix<double, 8, 1> zdot;
    for (int r = 0; r < 8; ++r) {
      A.row(r) += f[r].v.transpose() * dt;
      zdot[r] = f[r].a;
    }
    const Eigen::Matrix<double, 8, 8> expected = A * P0 * A.transpose();
    EXPECT_LT((ekf.full_covariance().block<3, 5>(0, 3) - expected.block<3, 5>(0, 3)).cwiseAbs().maxCoeff(),
              1e-12) << trial;
    const Eigen::Matrix<double, 8, 1> next = z + zdot * dt;
    EXPECT_LT((ekf.full_state().head<2>() - next.head<2>()).norm(), 1e-12) << trial;
    EXPECT_LT(std::abs(wrap_angle(ekf.full_state()[2] - next[2])), 1e-12) << trial;
    EXPECT_EQ(ekf.full_state().tail<5>(), z.tail<5>()) << trial;
  }
}

// The random baseline's exciting motion over one trial's (faulty) sensors.
struct RandomFlight {
  Simulator sim;
  RandomController controller;
  RandomFlight(const Config& c, std::uint64_t seed)
      : sim(c.sim, seed), controller(c.random, c.trial.dt, seed) {}
  // yawing: both robots also turn (slow sinusoids), as real robots do; the paper's flights
  // hold their headings (r = 0), where a yaw-rate gain is invisible and does nothing.
  Measurements step(int k, bool yawing = false) {
    ControllerStatus status;
    ControllerInput in;
    in.step = k;
    Input u = controller.command(in, status);
    if (yawing) {
      const double t = 0.01 * k;
      u[kRi] = 0.5 * std::sin(0.3 * t);
      u[kRj] = 0.4 * std::cos(0.23 * t + 1.0);
    }
    return sim.step(u);
  }
};

// On odometry 20 % slow on robot i, 20 % fast on j, yaw rates 0.6 and 1.6 times the truth,
// and a radio 0.65 m long: started near the truth, the filter finds the inverse scales and
// the gains within 5 % and the offset within 0.25 m (the offset trades with the distance
// and is the weakest direction) over 90 s of random motion with turning, on each of four
// seeds, with a position RMSE of 0.09-0.29 m over the last 30 s where the three-state filter
// on the same data is 3.1-3.4 m off.
TEST(Calibration, TheFilterFindsTheScalesAndTheOffsetOfFaultySensors) {
  Config c = config_of(
      "faults:\n  speed_scale_i: 0.8\n  speed_scale_j: 1.2\n  yaw_rate_scale_i: 0.6\n"
      "  yaw_rate_scale_j: 1.6\n  range_offset: 0.65\n");
  const double expected[5] = {1.0 / 0.8, 1.0 / 1.2, 1.0 / 0.6, 1.0 / 1.6, 0.65};
  for (std::uint64_t seed : {21u, 22u, 23u, 24u}) {
    RandomFlight flight(c, seed);
    CalibratingEkf calibrating(c.ekf);
    RelativeEkf plain(c.ekf);
    const State x0 = flight.sim.relative_truth() + State(0.3, -0.3, 0.05);
    const Covariance P0 = Eigen::Vector3d(0.2, 0.2, 0.01).asDiagonal();
    calibrating.reset(x0, P0);
    plain.reset(x0, P0);
    double err_cal = 0.0, err_plain = 0.0;
    int n = 0;
    const int steps = 9000;
    for (int k = 0; k < steps; ++k) {
      const Measurements m = flight.step(k, true);
      calibrating.predict(m.velocities, c.trial.dt);
      plain.predict(m.velocities, c.trial.dt);
      if (m.has_range) {
        calibrating.update(range_measurement(m.range, 0.0, c.ekf));
        plain.update(range_measurement(m.range, 0.0, c.ekf));
      }
      if (k >= steps - 3000) {  // the last 30 s
        const State truth = flight.sim.relative_truth();
        err_cal += (calibrating.state() - truth).head<2>().squaredNorm();
        err_plain += (plain.state() - truth).head<2>().squaredNorm();
        ++n;
      }
    }
    const Eigen::Matrix<double, 5, 1> cal = calibrating.calibration();
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(cal[i], expected[i], 0.05 * expected[i]) << "seed " << seed << ", gain " << i;
    }
    EXPECT_NEAR(cal[4], expected[4], 0.25) << "seed " << seed << ", range offset";
    const double rmse_cal = std::sqrt(err_cal / n), rmse_plain = std::sqrt(err_plain / n);
    EXPECT_LT(rmse_cal, 0.35) << "seed " << seed;
    EXPECT_GT(rmse_plain, 5.0 * rmse_cal) << "seed " << seed;
  }
}

// With no calibration uncertainty and sensors that are right, it is the paper's filter.
TEST(Calibration, WithoutCalibrationUncertaintyItIsThePaperFilter) {
  Config c = load_config(std::nullopt).config;
  EkfParams p = c.ekf;
  p.speed_gain_std = p.yaw_rate_gain_std = p.range_offset_std = 1e-30;
  p.gain_walk_std = p.range_offset_walk_std = 0.0;
  RelativeEkf plain(p);
  CalibratingEkf calibrating(p);
  RandomFlight flight(c, 7);
  const State x0 = flight.sim.relative_truth() + State(0.5, -0.5, 0.1);
  const Covariance P0 = Eigen::Vector3d(1.0, 1.0, 0.05).asDiagonal();
  plain.reset(x0, P0);
  calibrating.reset(x0, P0);
  for (int k = 0; k < 3000; ++k) {
    const Measurements m = flight.step(k);
    plain.predict(m.velocities, c.trial.dt);
    calibrating.predict(m.velocities, c.trial.dt);
    if (!m.has_range) continue;
    const MeasurementUpdate a = plain.update(range_measurement(m.range, 0.0, p));
    const MeasurementUpdate b = calibrating.update(range_measurement(m.range, 0.0, p));
    ASSERT_NEAR(a.innovation, b.innovation, 1e-9) << k;
  }
  EXPECT_LT((plain.state() - calibrating.state()).norm(), 1e-9);
  EXPECT_LT((plain.covariance() - calibrating.covariance()).norm(), 1e-9);
}

// --- the known calibration ----------------------------------------------------------------

// It inverts the fault model: the faulty simulator's odometry and ranges, corrected with the
// same numbers, are the clean simulator's (to rounding); the identity changes no bit.
TEST(Calibration, AKnownCalibrationUndoesTheFaultModel) {
  const Config clean = load_config(std::nullopt).config;
  const Config faulty = config_of(
      "faults:\n  speed_scale_i: 0.88\n  speed_scale_j: 1.1\n  yaw_rate_scale_i: 0.7\n"
      "  range_scale: 1.048\n  range_offset: 0.65\n"
      "calibration:\n  speed_gain_i: 1.1363636363636365\n  speed_gain_j: 0.9090909090909091\n"
      "  yaw_rate_gain_i: 1.4285714285714286\n  range_scale: 1.048\n  range_offset: 0.65\n");
  const SensorCalibration& cal = faulty.estimator.calibration;
  const SensorCalibration identity = clean.estimator.calibration;
  ASSERT_TRUE(identity.identity());
  ASSERT_FALSE(cal.identity());
  Simulator a(clean.sim, 5), b(faulty.sim, 5);
  Rng rng(15);
  for (int k = 0; k < 2000; ++k) {
    Input u = random_inputs(rng, 1, true)[0];
    const Measurements ma = a.step(u), mb = b.step(u);
    EXPECT_LT((cal.corrected(mb.velocities) - ma.velocities).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(identity.corrected(ma.velocities), ma.velocities);
    if (ma.has_range) {
      EXPECT_NEAR(cal.corrected_range(mb.range), ma.range, 1e-12);
      EXPECT_EQ(identity.corrected_range(ma.range), ma.range);
    }
  }
}

// The swarm's estimators do not calibrate: asked to, they refuse instead of ignoring it.
TEST(Calibration, TheSwarmRefusesACalibrationItWouldIgnore) {
  for (const char* yaml : {"ekf:\n  calibration_states: true\n", "calibration:\n  range_offset: 0.65\n"}) {
    const Config c = config_of(yaml);
    for (const char* kind : {"joint", "star"}) {
      try {
        make_swarm_estimator(kind, 4, c.estimator, c.ekf);
        ADD_FAILURE() << kind << " accepted " << yaml;
      } catch (const std::invalid_argument& e) {
        EXPECT_THAT(e.what(), HasSubstr("the pair's only"));
      }
    }
  }
  const Config plain = load_config(std::nullopt).config;
  EXPECT_NE(make_swarm_estimator("joint", 4, plain.estimator, plain.ekf), nullptr);
}

TEST(Calibration, ConfigErrorsNameTheKey) {
  EXPECT_THAT(error_of("ekf:\n  bias_states: true\n  calibration_states: true\n"),
              HasSubstr("key 'ekf.calibration_states': value 'true' cannot be on with ekf.bias_states"));
  EXPECT_THAT(error_of("calibration:\n  range_scale: 0\n"),
              HasSubstr("user.yaml:2: key 'calibration.range_scale': value '0' is outside [0.1, 10]"));
  EXPECT_THAT(error_of("calibration:\n  speed_gain_j: .nan\n"),
              HasSubstr("key 'calibration.speed_gain_j': value '.nan' is not a finite number"));
  EXPECT_THAT(error_of("ekf:\n  speed_gain_std: 0\n"), HasSubstr("key 'ekf.speed_gain_std'"));
  EXPECT_EQ(error_of("ekf:\n  calibration_states: true\n"), "");
}

}  // namespace
}  // namespace obsloc
