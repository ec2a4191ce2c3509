// The relative EKF (eq. 3-4) and the EKF bank.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/ekf_bank.hpp"
#include "obsloc/control/random_controller.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

Config default_config() { return load_config(std::nullopt).config; }

// Flies the random baseline (an exciting motion) and feeds the estimator.
struct Flight {
  Simulator sim;
  RandomController controller;
  Flight(const Config& c, std::uint64_t seed)
      : sim(c.sim, seed), controller(c.random, c.trial.dt, seed) {}
  Measurements step(std::int64_t k) {
    ControllerStatus status;
    ControllerInput in;
    in.step = k;
    return sim.step(controller.command(in, status));
  }
};

Eigen::Vector3d error_of(const State& est, const State& truth) {
  Eigen::Vector3d e = est - truth;
  e[2] = wrap_angle(e[2]);
  return e;
}

TEST(Ekf, ConvergesFromAWrongStartOnNoiseFreeExcitingMotion) {
  Config c = default_config();
  c.sim.velocity_noise_std = c.sim.yaw_rate_noise_std = c.sim.range_noise_std = 0.0;
  for (std::uint64_t seed : {1, 2, 3, 4, 5}) {
    Flight f(c, seed);
    EkfParams p = c.ekf;
    RelativeEkf ekf(p);
    const State truth0 = f.sim.relative_truth();
    ekf.reset(truth0 + State(1.0, -1.0, 0.3), Eigen::Vector3d(2.0, 2.0, 0.2).asDiagonal());
    const Eigen::Vector3d e0 = error_of(ekf.state(), truth0);
    for (int k = 0; k < 4000; ++k) {
      const Measurements m = f.step(k);
      ekf.predict(m.velocities, c.trial.dt);
      ekf.update(range_measurement(m.range, m.height_j - m.height_i, ekf.params()));
    }
    const Eigen::Vector3d e = error_of(ekf.state(), f.sim.relative_truth());
    EXPECT_LT(e.head<2>().norm(), 0.03 * e0.head<2>().norm()) << "seed " << seed;
    EXPECT_LT(std::abs(e[2]), 0.03) << "seed " << seed;
  }
}

// NEES of a filter whose noise model matches the simulator, started from a draw of its own
// prior: the mean over 50 runs must sit in the chi-square(3 * 50) 95 % band.
TEST(Ekf, NeesOverFiftySeededRunsIsInsideTheChiSquareBand) {
  Config c = default_config();
  const int runs = 50, steps = 1500;
  const Eigen::Vector3d p0(0.05, 0.05, 0.01);
  std::vector<double> mean_nees(steps, 0.0);
  for (int r = 0; r < runs; ++r) {
    Flight f(c, 1000 + r);
    RelativeEkf ekf(c.ekf);
    Rng rng(5000 + r);
    const State truth0 = f.sim.relative_truth();
    const State start = truth0 + State(rng.normal(std::sqrt(p0[0])), rng.normal(std::sqrt(p0[1])),
                                       rng.normal(std::sqrt(p0[2])));
    ekf.reset(start, p0.asDiagonal());
    for (int k = 0; k < steps; ++k) {
      const Measurements m = f.step(k);
      ekf.predict(m.velocities, c.trial.dt);
      ekf.update(range_measurement(m.range, m.height_j - m.height_i, ekf.params()));
      const Eigen::Vector3d e = error_of(ekf.state(), f.sim.relative_truth());
      mean_nees[k] += e.dot(ekf.covariance().inverse() * e) / runs;
    }
  }
  // chi-square(150) 2.5 % and 97.5 % quantiles, divided by the 50 runs.
  const double lo = 117.98 / runs, hi = 185.80 / runs;
  int inside = 0;
  double time_mean = 0.0;
  for (double v : mean_nees) {
    inside += (v >= lo && v <= hi) ? 1 : 0;
    time_mean += v / steps;
  }
  EXPECT_GE(static_cast<double>(inside) / steps, 0.85) << "time-averaged NEES " << time_mean;
  EXPECT_GT(time_mean, lo);
  EXPECT_LT(time_mean, hi);
}

TEST(Ekf, CovarianceStaysSymmetricPositiveDefiniteOverLongRuns) {
  Config c = default_config();
  Flight f(c, 42);
  RelativeEkf ekf(c.ekf);
  double worst_asymmetry = 0.0, smallest_eigenvalue = 1e300;
  for (int k = 0; k < 100000; ++k) {  // 1000 s
    const Measurements m = f.step(k);
    ekf.predict(m.velocities, c.trial.dt);
    ekf.update(range_measurement(m.range, m.height_j - m.height_i, ekf.params()));
    const Covariance& P = ekf.covariance();
    worst_asymmetry = std::max(worst_asymmetry, (P - P.transpose()).cwiseAbs().maxCoeff());
    if (k % 100 == 0) {
      smallest_eigenvalue = std::min(
          smallest_eigenvalue, Eigen::SelfAdjointEigenSolver<Covariance>(P).eigenvalues().minCoeff());
    }
    ASSERT_TRUE(P.allFinite()) << "step " << k;
  }
  EXPECT_EQ(worst_asymmetry, 0.0);
  EXPECT_GT(smallest_eigenvalue, 0.0);
}

TEST(Ekf, YawStaysWrappedUnderYawRates) {
  Config c = default_config();
  RelativeEkf ekf(c.ekf);
  ekf.reset(State(1.0, 1.0, 3.0), Covariance::Identity());
  Input u = Input::Zero();
  u[kRj] = 2.0;
  for (int k = 0; k < 1000; ++k) {
    ekf.predict(u, 0.01);
    ASSERT_GE(ekf.state()[2], -kPi);
    ASSERT_LT(ekf.state()[2], kPi);
  }
  EXPECT_NEAR(ekf.state()[2], wrap_angle(3.0 + 20.0), 1e-9);
}

TEST(Ekf, MahalanobisGateRejectsAnOutlierOnlyWhenEnabled) {
  Config c = default_config();
  EkfParams p = c.ekf;
  p.gating = true;
  RelativeEkf gated(p), open(c.ekf);
  const Covariance P0 = Eigen::Vector3d(0.05, 0.05, 0.01).asDiagonal();
  gated.reset(State(3.0, 0.0, 0.0), P0);
  open.reset(State(3.0, 0.0, 0.0), P0);
  const MeasurementUpdate g = gated.update(range_measurement(8.0, 0.0, gated.params()));  // 5 m too long: NLOS-like
  const MeasurementUpdate o = open.update(range_measurement(8.0, 0.0, open.params()));
  EXPECT_TRUE(g.gated);
  EXPECT_FALSE(g.used);
  EXPECT_EQ(gated.state(), State(3.0, 0.0, 0.0));
  EXPECT_TRUE(o.used);
  EXPECT_GT(open.state()[0], 3.5);
  const MeasurementUpdate ok = gated.update(range_measurement(3.05, 0.0, gated.params()));  // a plausible range passes
  EXPECT_TRUE(ok.used);
}

// The paper's single EKF from zero can lock onto a wrong solution; the bank must not.
TEST(EkfBank, ConvergesFromTheZeroPriorOverSeeds) {
  Config c = default_config();
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    Flight f(c, seed);
    EkfBank bank(c.estimator, c.ekf);
    int max_hypotheses = 0;
    for (int k = 0; k < 2000; ++k) {  // 20 s
      const Measurements m = f.step(k);
      bank.predict(m.velocities, c.trial.dt);
      bank.update(range_measurement(m.range, m.height_j - m.height_i, c.ekf));
      max_hypotheses = std::max(max_hypotheses, bank.hypotheses());
    }
    const Eigen::Vector3d e = error_of(bank.state(), f.sim.relative_truth());
    EXPECT_LT(e.head<2>().norm(), 0.5) << "seed " << seed;
    EXPECT_LT(std::abs(e[2]), 0.25) << "seed " << seed;
    EXPECT_EQ(max_hypotheses, c.estimator.bearings * c.estimator.yaws);
    EXPECT_LT(bank.hypotheses(), max_hypotheses) << "pruning never happened, seed " << seed;
  }
}

TEST(EkfBank, StartsOnTheFirstRangeCircle) {
  Config c = default_config();
  EkfBank bank(c.estimator, c.ekf);
  EXPECT_EQ(bank.state(), c.ekf.initial_state);  // before any range: the prior
  bank.update(range_measurement(2.5, 0.0, c.ekf));
  EXPECT_NEAR(bank.state().head<2>().norm(), 2.5, 0.05);
  EXPECT_EQ(bank.hypotheses(), c.estimator.bearings * c.estimator.yaws);
}

// Kidnapped: 20 s on one pair, then the ranges and velocities of another pair (another seed)
// whose relative state is elsewhere: a converged bank is then locked on a wrong estimate.
struct Kidnapped {
  bool recovered = false;        // converged on the second pair by the end (60 s)
  long restarts_before = -1;     // restarts in the first 20 s
  long restarts = 0;
  bool restart_kept_estimate = true;  // each restart keeps reporting the hypothesis it had
};

Kidnapped kidnap(const Config& c, std::uint64_t seed) {
  Flight first(c, seed), second(c, seed + 100);
  EkfBank bank(c.estimator, c.ekf);
  Kidnapped out;
  for (int k = 0; k < 6000; ++k) {
    const Measurements m1 = first.step(k), m2 = second.step(k);
    const Measurements& m = k < 2000 ? m1 : m2;
    if (k == 2000) out.restarts_before = bank.restarts();
    bank.predict(m.velocities, c.trial.dt);
    const long before = bank.restarts();
    const State estimate_before = bank.state();
    bank.update(range_measurement(m.range, m.height_j - m.height_i, c.ekf));
    if (bank.restarts() > before) {
      // The new bank holds every initial hypothesis and, reported, the one it had.
      out.restart_kept_estimate &=
          bank.hypotheses() == c.estimator.bearings * c.estimator.yaws + 1 &&
          (bank.state() - estimate_before).head<2>().norm() < 0.1;
    }
  }
  const Eigen::Vector3d e = error_of(bank.state(), second.sim.relative_truth());
  out.recovered = e.head<2>().norm() < 0.5 && std::abs(e[2]) < 0.25;
  out.restarts = bank.restarts();
  return out;
}

// With the restart on, the median NIS exposes the lost bank, which starts again and
// converges on the new pair; with it off, it stays wrong. Ten seeds; margins on counts
// (measured: 10 of 10 recover with the restart, 1 of 10 without).
TEST(EkfBank, RestartsWhenTheInnovationsSayItIsLostAndConvergesAgain) {
  Config on = default_config();
  on.estimator.restart_median_nis = 3.0;
  Config off = on;
  off.estimator.restart_median_nis = 0.0;
  int recovered_on = 0, recovered_off = 0, seeds_restarted = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const Kidnapped a = kidnap(on, seed), b = kidnap(off, seed);
    EXPECT_EQ(a.restarts_before, 0) << "restart on consistent data, seed " << seed;
    EXPECT_TRUE(a.restart_kept_estimate) << "seed " << seed;
    EXPECT_EQ(b.restarts, 0);
    seeds_restarted += a.restarts > 0 ? 1 : 0;
    recovered_on += a.recovered ? 1 : 0;
    recovered_off += b.recovered ? 1 : 0;
  }
  EXPECT_GE(seeds_restarted, 9);
  EXPECT_GE(recovered_on, 9);
  EXPECT_LE(recovered_off, 5);
  RecordProperty("recovered_on", recovered_on);
  RecordProperty("recovered_off", recovered_off);
}

// With the gate on, a lost bank's gate rejects nearly every range (lock-out), so the median
// of the fused ones never fills; the run of gated ranges restarts it (measured: 9 of 10 seeds
// recover with it, 1 of 10 without).
TEST(EkfBank, RestartsAfterTheGateLocksItOut) {
  Config on = default_config();
  on.ekf.gating = true;
  on.estimator.restart_median_nis = 3.0;
  Config median_only = on;
  median_only.estimator.restart_gated_run = 1000000;
  int recovered_on = 0, recovered_median_only = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const Kidnapped a = kidnap(on, seed), b = kidnap(median_only, seed);
    EXPECT_EQ(a.restarts_before, 0) << "seed " << seed;
    recovered_on += a.recovered ? 1 : 0;
    recovered_median_only += b.recovered ? 1 : 0;
  }
  EXPECT_GE(recovered_on, 8);
  EXPECT_LE(recovered_median_only, 5);
  RecordProperty("recovered_on", recovered_on);
  RecordProperty("recovered_median_only", recovered_median_only);
}

// A 3-s NLOS burst (every range 1 m too long) that the gate rejects does not restart the
// bank: the gate already keeps those ranges out, and a bank restarted on a biased circle,
// broad and ungated in effect, trades the right hypothesis for wrong ones (measured on the
// severe NLOS campaign: 25 -> 13 of 30 NMPC trials when gated ranges counted).
TEST(EkfBank, GatedRangesOfAnNlosBurstDoNotRestartIt) {
  Config c = default_config();
  c.estimator.restart_median_nis = 3.0;
  c.ekf.gating = true;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Flight f(c, seed);
    EkfBank bank(c.estimator, c.ekf);
    long gated = 0;
    for (int k = 0; k < 4000; ++k) {  // 20 s clean, 3 s NLOS, 17 s clean
      const Measurements m = f.step(k);
      const double bias = (k >= 2000 && k < 2300) ? 1.0 : 0.0;
      bank.predict(m.velocities, c.trial.dt);
      gated += bank.update(range_measurement(m.range + bias, m.height_j - m.height_i, c.ekf)).gated ? 1 : 0;
    }
    EXPECT_GT(gated, 250) << "seed " << seed;  // the burst was gated
    EXPECT_EQ(bank.restarts(), 0) << "seed " << seed;
    const Eigen::Vector3d e = error_of(bank.state(), f.sim.relative_truth());
    EXPECT_LT(e.head<2>().norm(), 0.5) << "seed " << seed;
  }
}

// A campaign trial the bank loses without its restart (campaign seed 19, trial 20 of the
// NMPC): the plan stalls on constant velocities at the input bounds (Ceres rejects the
// projected steps) while the filter drifts off with a shrinking covariance, and the pair
// flies apart (40 and 95 m RMSE). The default restart fires and the trial converges. Pinned
// by its trial seed: if a change elsewhere stops this trial from being lost without the
// restart, find another with `.venv/bin/obsloc-compare` on a default vs `restart_median_nis: 0`
// campaign (docs/results.md, "Deviations from the paper": 2 of 600 trials).
TEST(EkfBank, DefaultRestartRescuesACampaignTrialLostWithoutIt) {
  LoadedConfig on = load_config(std::nullopt);
  ASSERT_GT(on.config.estimator.restart_median_nis, 0.0);
  on.config.trial.duration = 20.0;  // converged by 8 s with the restart; tens of metres off by 20 s without
  // The trial was lost under the NMPC of the time: states rolled out every step, Ceres'
  // default line search (cubic, 20 step sizes).
  on.config.nmpc.warm_start_states = "roll_out";
  on.config.nmpc.line_search_interpolation = "cubic";
  on.config.nmpc.line_search_iterations = 20;
  LoadedConfig off = on;
  off.config.estimator.restart_median_nis = 0.0;
  TrialSpec spec;
  spec.controller = "nmpc";
  spec.seed = 11682822177170421693ULL;
  const TrialResult with = run_trial(on, spec), without = run_trial(off, spec);
  EXPECT_FALSE(without.metrics.converged_all());
  EXPECT_EQ(without.estimator_restarts, 0);
  EXPECT_GT(std::hypot(without.metrics.axis[0].rmse_last, without.metrics.axis[1].rmse_last), 5.0);
  EXPECT_TRUE(with.metrics.converged_all());
  EXPECT_GE(with.estimator_restarts, 1);
  EXPECT_LT(std::hypot(with.metrics.axis[0].rmse_last, with.metrics.axis[1].rmse_last), 0.2);
}

// On consistent data the restart does not fire: 10 seeds of 60 s of the random baseline.
TEST(EkfBank, DoesNotRestartOnConsistentData) {
  Config c = default_config();
  c.estimator.restart_median_nis = 3.0;
  for (std::uint64_t seed = 11; seed <= 20; ++seed) {
    Flight f(c, seed);
    EkfBank bank(c.estimator, c.ekf);
    for (int k = 0; k < 6000; ++k) {
      const Measurements m = f.step(k);
      bank.predict(m.velocities, c.trial.dt);
      bank.update(range_measurement(m.range, m.height_j - m.height_i, c.ekf));
    }
    EXPECT_EQ(bank.restarts(), 0) << "seed " << seed;
  }
}

}  // namespace
}  // namespace obsloc
