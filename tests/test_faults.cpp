// Injected sensor faults: each does what it says, draws from its own stream, leaves the
// fault-free simulator as it was, is validated in the config, and the estimator copes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "fixed_seed_trials.hpp"
#include "config_error.hpp"
#include "obsloc/model/steps.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/app/trial.hpp"

namespace obsloc {
namespace {

using ::testing::HasSubstr;

Config config_of(const std::string& yaml) { return load_config_text(yaml, "faults.yaml").config; }

Input some_command(int k) {
  Input u;
  u << std::sin(0.01 * k), std::cos(0.02 * k), 0.3 * std::sin(0.005 * k), 1.0, -0.5, 0.2;
  return u;
}

// A different flight (another controller) over the same trial.
Input other_command(int k) { return -0.5 * some_command(3 * k + 11); }

// Flies `steps` steps of `command` and returns what the estimator receives.
template <class Command>
std::vector<Measurements> fly(const SimParams& p, std::uint64_t seed, int steps, Command command) {
  Simulator sim(p, seed);
  std::vector<Measurements> out;
  out.reserve(static_cast<std::size_t>(steps));
  for (int k = 0; k < steps; ++k) out.push_back(sim.step(command(k)));
  return out;
}

std::vector<Measurements> fly(const SimParams& p, std::uint64_t seed, int steps) {
  return fly(p, seed, steps, some_command);
}

// --- faults off ----------------------------------------------------------------------------

// With no fault configured the simulator is the pre-fault one: velocities are the command
// plus the noise stream's draws in their fixed order, the range is the truth plus the next
// draw, every range_period_steps.
TEST(Faults, OffTheMeasurementsAreTheCleanSensorModel) {
  SimParams p = config_of("sim:\n  range_period_steps: 3\n").sim;
  ASSERT_FALSE(p.faults.any());
  const std::uint64_t seed = 17;
  Simulator sim(p, seed);
  Rng noise = make_rng(seed, RngStream::kSensorNoise);
  for (int k = 0; k < 2000; ++k) {
    const Input u = some_command(k);
    const Measurements m = sim.step(u);
    for (int a = 0; a < 6; ++a) {
      const bool yaw = (a == kRi || a == kRj);
      ASSERT_EQ(m.velocities[a], u[a] + noise.normal(yaw ? p.yaw_rate_noise_std : p.velocity_noise_std));
    }
    const double range_noise = noise.normal(p.range_noise_std);
    ASSERT_EQ(m.has_range, (k + 1) % 3 == 0) << k;
    if (m.has_range) {
      ASSERT_EQ(m.range, std::max(0.0, sim.true_distance() + range_noise));
    }
  }
}

// Fault keys set to values that inject nothing (rates 0, durations and bias ranges set)
// leave every measurement bit-identical.
TEST(Faults, InertSettingsChangeNothing) {
  const SimParams off = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams inert = config_of(
                              "faults:\n  dropout_burst_duration: 3.0\n  nlos_burst_duration: 0.2\n"
                              "  nlos_bias: [1.0, 1.5]\n  range_delay: 0.0\n")
                              .sim;
  ASSERT_FALSE(inert.faults.any());
  const auto a = fly(off, 4, 3000), b = fly(inert, 4, 3000);
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].velocities, b[k].velocities);
    ASSERT_EQ(a[k].has_range, b[k].has_range);
    ASSERT_EQ(a[k].range, b[k].range);
  }
}

// --- dropouts ------------------------------------------------------------------------------

TEST(Faults, IndependentDropoutsLoseTheConfiguredFraction) {
  const double p = 0.2;
  const SimParams sim = config_of("faults:\n  dropout_probability: 0.2\n").sim;
  const int n = 100000;
  const auto m = fly(sim, 5, n);
  int lost = 0;
  for (const auto& x : m) lost += x.has_range ? 0 : 1;
  // Binomial: 5 standard deviations (0.0063 here).
  EXPECT_NEAR(static_cast<double>(lost) / n, p, 5.0 * std::sqrt(p * (1.0 - p) / n));
  EXPECT_EQ(Simulator(sim, 5).faults().ranges_dropped(), 0);
}

// Bursts cover whole multiples of their duration (a burst may start right after another)
// and, a burst starting with probability q at a step outside one and lasting L steps, the
// fraction of time lost is L / (L + (1 - q) / q).
TEST(Faults, DropoutBurstsLastTheirDurationAndCoverTheExpectedFraction) {
  const SimParams sim =
      config_of("faults:\n  dropout_burst_rate: 0.5\n  dropout_burst_duration: 0.4\n").sim;
  ASSERT_EQ(whole_steps(sim.faults.dropout_burst_duration, sim.dt), 40);
  ASSERT_DOUBLE_EQ(sim.faults.dropout_burst_rate * sim.dt, 0.005);
  const int n = 400000;
  const auto m = fly(sim, 6, n);
  int lost = 0, run = 0, runs = 0;
  for (int k = 0; k < n; ++k) {
    if (!m[k].has_range) {
      ++lost;
      ++run;
    } else if (run > 0) {
      ASSERT_EQ(run % 40, 0) << "a dropout run of " << run << " steps ending at step " << k;
      ++runs;
      run = 0;
    }
  }
  EXPECT_GT(runs, 500);
  const double q = 0.005, L = 40.0;
  const double expected = L / (L + (1.0 - q) / q);  // 0.167
  EXPECT_NEAR(static_cast<double>(lost) / n, expected, 0.1 * expected);
}

// The ranges that do arrive are the clean ones, bit for bit: dropouts draw from their own
// stream and do not shift the sensor noise. The velocities are untouched.
TEST(Faults, DeliveredRangesKeepTheirNoise) {
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams faulty =
      config_of("faults:\n  dropout_probability: 0.3\n  dropout_burst_rate: 0.2\n").sim;
  const auto a = fly(clean, 9, 20000), b = fly(faulty, 9, 20000);
  int delivered = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].velocities, b[k].velocities);
    if (b[k].has_range) {
      ASSERT_EQ(b[k].range, a[k].range) << k;
      ++delivered;
    }
  }
  EXPECT_GT(delivered, 10000);
  EXPECT_LT(delivered, 16000);
}

// --- NLOS ----------------------------------------------------------------------------------

TEST(Faults, NlosBurstsAddOnePositiveBiasInRangePerBurst) {
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams faulty = config_of(
                               "faults:\n  nlos_burst_rate: 0.3\n  nlos_burst_duration: 0.5\n"
                               "  nlos_bias: [0.3, 2.0]\n")
                               .sim;
  const int n = 200000;
  const auto a = fly(clean, 12, n), b = fly(faulty, 12, n);
  int biased = 0, run = 0, bursts = 0;
  double run_bias = 0.0, bias_min = 1e9, bias_max = -1e9;
  for (int k = 0; k < n; ++k) {
    ASSERT_TRUE(b[k].has_range);
    const double bias = b[k].range - a[k].range;
    if (bias != 0.0) {
      ASSERT_GE(bias, 0.3 - 1e-9) << k;
      ASSERT_LT(bias, 2.0 + 1e-9) << k;
      // One bias per burst (a burst can follow another at once: then the bias changes and
      // the run is a multiple of the duration).
      if (run % 50 == 0) {
        run_bias = bias;
        ++bursts;
        bias_min = std::min(bias_min, bias);
        bias_max = std::max(bias_max, bias);
      }
      ASSERT_NEAR(bias, run_bias, 1e-9) << k;
      ++run;
      ++biased;
    } else {
      ASSERT_EQ(run % 50, 0) << "an NLOS run of " << run << " steps ending at step " << k;
      run = 0;
    }
  }
  EXPECT_GT(bursts, 300);
  // The burst biases spread over [0.3, 2].
  EXPECT_LT(bias_min, 0.4);
  EXPECT_GT(bias_max, 1.9);
  const double q = 0.003, L = 50.0;
  const double expected = L / (L + (1.0 - q) / q);  // 0.131
  EXPECT_NEAR(static_cast<double>(biased) / n, expected, 0.1 * expected);
}

// Paired trials: another flight of the same trial sees the same dropouts and NLOS biases,
// and turning NLOS on does not move the dropouts (one sub-stream per fault).
TEST(Faults, FaultSequenceDependsOnTheSeedAloneAndEachFaultHasItsOwnStream) {
  const std::string both =
      "faults:\n  dropout_probability: 0.2\n  dropout_burst_rate: 0.2\n"
      "  nlos_burst_rate: 0.3\n  nlos_burst_duration: 0.5\n";
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams faulty = config_of(both).sim;
  const SimParams dropout_only =
      config_of("faults:\n  dropout_probability: 0.2\n  dropout_burst_rate: 0.2\n").sim;
  const int n = 20000;
  const auto clean_a = fly(clean, 21, n), clean_b = fly(clean, 21, n, other_command);
  const auto faulty_a = fly(faulty, 21, n), faulty_b = fly(faulty, 21, n, other_command);
  const auto dropout_a = fly(dropout_only, 21, n);
  const auto other_seed = fly(faulty, 22, n);
  int nlos = 0, differ = 0;
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(faulty_a[k].has_range, faulty_b[k].has_range) << k;
    ASSERT_EQ(faulty_a[k].has_range, dropout_a[k].has_range) << k;
    if (faulty_a[k].has_range) {
      const double bias_a = faulty_a[k].range - clean_a[k].range;
      const double bias_b = faulty_b[k].range - clean_b[k].range;
      ASSERT_NEAR(bias_a, bias_b, 1e-9) << k;
      nlos += bias_a > 0.0 ? 1 : 0;
    }
    differ += faulty_a[k].has_range != other_seed[k].has_range ? 1 : 0;
  }
  EXPECT_GT(nlos, 500);
  EXPECT_GT(differ, 1000);  // another seed, other faults
}

// --- delays --------------------------------------------------------------------------------

TEST(Faults, RangeDelayShiftsTheRangesByExactlyDSteps) {
  const SimParams clean = config_of("sim:\n  range_period_steps: 3\n").sim;
  const SimParams delayed = config_of("sim:\n  range_period_steps: 3\nfaults:\n  range_delay: 0.07\n").sim;
  ASSERT_EQ(whole_steps(delayed.faults.range_delay, delayed.dt), 7);
  const int n = 3000, d = 7;
  const auto a = fly(clean, 3, n), b = fly(delayed, 3, n);
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(b[k].velocities, a[k].velocities) << k;
    if (k < d) {
      ASSERT_FALSE(b[k].has_range) << k;
    } else {
      ASSERT_EQ(b[k].has_range, a[k - d].has_range) << k;
      ASSERT_EQ(b[k].range, a[k - d].range) << k;
    }
  }
}

TEST(Faults, OdometryDelayShiftsTheVelocitiesByExactlyDSteps) {
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams delayed = config_of("faults:\n  odometry_delay: 0.2\n").sim;
  ASSERT_EQ(whole_steps(delayed.faults.odometry_delay, delayed.dt), 20);
  const int n = 3000, d = 20;
  const auto a = fly(clean, 3, n), b = fly(delayed, 3, n);
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(b[k].range, a[k].range) << k;
    if (k < d) {
      ASSERT_EQ(b[k].velocities, Input::Zero()) << k;  // nothing has arrived: hover
    } else {
      ASSERT_EQ(b[k].velocities, a[k - d].velocities) << k;
    }
  }
}

// --- velocity bias -------------------------------------------------------------------------

TEST(Faults, VelocityBiasShiftsTheMeanOfTheOdometry) {
  const SimParams biased =
      config_of("faults:\n  velocity_bias_i: [0.1, -0.2, 0.0]\n  velocity_bias_j: [0.0, 0.3, 0.02]\n").sim;
  Input bias;
  bias << 0.1, -0.2, 0.0, 0.0, 0.3, 0.02;
  const int n = 40000;
  const auto m = fly(biased, 8, n, [](int) { return Input::Zero(); });  // hovering
  Input sum = Input::Zero();
  for (const auto& x : m) sum += x.velocities;
  const Input mean = sum / n;
  for (int a = 0; a < 6; ++a) {
    const bool yaw = (a == kRi || a == kRj);
    const double sd = yaw ? biased.yaw_rate_noise_std : biased.velocity_noise_std;
    EXPECT_NEAR(mean[a], bias[a], 5.0 * sd / std::sqrt(n)) << "axis " << a;
  }
  // And exactly: the bias is added to the clean measurement.
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const auto a = fly(clean, 8, 100), b = fly(biased, 8, 100);
  for (int k = 0; k < 100; ++k) {
    ASSERT_LT((b[k].velocities - a[k].velocities - bias).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_EQ(b[k].range, a[k].range);
  }
}

// --- config --------------------------------------------------------------------------------

// --- scale and offset (uncalibrated sensors) ----------------------------------------------

// A constant scale multiplies each robot's measured speed and yaw rate (the noisy ones, bit
// for bit), and leaves the ranges alone.
TEST(Faults, OdometryScalesMultiplyEachRobotsMeasuredMotion) {
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams scaled = config_of(
                               "faults:\n  speed_scale_i: 0.8\n  speed_scale_j: 1.2\n"
                               "  yaw_rate_scale_i: 0.6\n  yaw_rate_scale_j: 1.6\n")
                               .sim;
  ASSERT_TRUE(scaled.faults.any());
  const auto a = fly(clean, 21, 3000), b = fly(scaled, 21, 3000);
  const double scale[6] = {0.8, 0.8, 0.6, 1.2, 1.2, 1.6};
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (int c = 0; c < 6; ++c) ASSERT_EQ(b[k].velocities[c], scale[c] * a[k].velocities[c]) << k;
    ASSERT_EQ(b[k].has_range, a[k].has_range);
    ASSERT_EQ(b[k].range, a[k].range);
  }
}

// A drifting scale wanders from its configured value as a random walk of the configured
// intensity, from the fault stream alone (the same drift whatever is flown), and the
// measured motion follows the scale of its step.
TEST(Faults, DriftingScalesWalkFromTheirStartOnTheirOwnStream) {
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams drifting =
      config_of("faults:\n  speed_scale_j: 1.1\n  scale_walk_std: 0.02\n").sim;
  const int n = 40000;  // 400 s: each scale's drift has std 0.02 * sqrt(400) = 0.4
  Simulator a(clean, 8), b(drifting, 8), c(drifting, 8);
  std::vector<double> drift_sq(4, 0.0);
  Eigen::Vector4d previous(1.0, 1.0, 1.1, 1.0);
  double step_sq = 0.0;
  for (int k = 0; k < n; ++k) {
    const Measurements ma = a.step(some_command(k));
    const Measurements mb = b.step(some_command(k));
    c.step(other_command(k));
    const Eigen::Vector4d s = b.faults().odometry_scales();
    ASSERT_EQ(s, c.faults().odometry_scales()) << "the drift depends on the flight at step " << k;
    ASSERT_EQ(mb.velocities[kVjx], s[2] * ma.velocities[kVjx]);
    ASSERT_EQ(mb.velocities[kRi], s[1] * ma.velocities[kRi]);
    ASSERT_GE(s.minCoeff(), 0.1);
    step_sq += (s - previous).squaredNorm() / 4.0;
    previous = s;
  }
  // Per-step increments: std 0.02 * sqrt(0.01) = 0.002 (within 5 %, 160000 draws).
  EXPECT_NEAR(std::sqrt(step_sq / n), 0.002, 0.0001);
  const Eigen::Vector4d end = b.faults().odometry_scales();
  EXPECT_NE(end[2], 1.1);
  EXPECT_GT((end - Eigen::Vector4d(1.0, 1.0, 1.1, 1.0)).cwiseAbs().maxCoeff(), 0.05);
}

// An uncalibrated range is scale * d + offset of the clean noisy range; an outage loses
// every range measured inside its window, counted as dropped, and nothing outside it.
TEST(Faults, RangeScaleOffsetAndOutage) {
  const SimParams clean = config_of("trial:\n  dt: 0.01\n").sim;
  const SimParams faulty = config_of(
                               "faults:\n  range_scale: 1.048\n  range_offset: 0.65\n"
                               "  range_outage: [2.0, 5.5]\n")
                               .sim;
  Simulator a(clean, 3), b(faulty, 3);
  int lost = 0;
  for (int k = 0; k < 1000; ++k) {
    const Measurements ma = a.step(some_command(k)), mb = b.step(some_command(k));
    ASSERT_EQ(mb.velocities, ma.velocities);
    const double t = static_cast<double>(mb.range_step) * clean.dt;
    if (t >= 2.0 && t < 5.5) {
      ASSERT_FALSE(mb.has_range) << "t = " << t;
      ++lost;
    } else {
      ASSERT_EQ(mb.has_range, ma.has_range);
      ASSERT_EQ(mb.range, std::max(0.0, 1.048 * ma.range + 0.65)) << k;
    }
  }
  EXPECT_EQ(lost, 350);
  EXPECT_EQ(b.faults().ranges_dropped(), 350);
}

TEST(Faults, DefaultIsOff) {
  const Config c = load_config(std::nullopt).config;
  EXPECT_FALSE(c.sim.faults.any());
  EXPECT_EQ(c.sim.faults.dropout_probability, 0.0);
  EXPECT_EQ(c.sim.faults.range_delay, 0.0);
  EXPECT_EQ(c.sim.faults.odometry_delay, 0.0);
}

TEST(Faults, ConfigRejectsBadValuesNamingFileLineKeyAndValue) {
  EXPECT_THAT(error_of("faults:\n  dropout_probability: 1.5\n"),
              HasSubstr("user.yaml:2: key 'faults.dropout_probability': value '1.5' is outside [0, 1]"));
  EXPECT_THAT(error_of("faults:\n  dropout_probability: -0.1\n"), HasSubstr("outside [0, 1]"));
  EXPECT_THAT(error_of("faults:\n  dropout_probability: often\n"),
              HasSubstr("user.yaml:2: key 'faults.dropout_probability': value 'often' is not a number"));
  EXPECT_THAT(error_of("trial:\n  dt: 0.01\nfaults:\n  range_delay: 0.015\n"),
              HasSubstr("user.yaml:4: key 'faults.range_delay': value '0.015' is not a whole number of steps of 0.01 s"));
  EXPECT_THAT(error_of("faults:\n  odometry_delay: -0.01\n"),
              HasSubstr("key 'faults.odometry_delay': value '-0.01' is outside"));
  EXPECT_THAT(error_of("faults:\n  nlos_burst_duration: 0.333\n"),
              HasSubstr("key 'faults.nlos_burst_duration': value '0.333' is not a whole number"));
  EXPECT_THAT(error_of("faults:\n  nlos_bias: [2.0, 0.3]\n"),
              HasSubstr("user.yaml:2: key 'faults.nlos_bias': value [2, 0.3] must be ordered [min, max]"));
  EXPECT_THAT(error_of("faults:\n  nlos_bias: [-0.5, 1.0]\n"), HasSubstr("key 'faults.nlos_bias'"));
  EXPECT_THAT(error_of("faults:\n  nlos_bias: [0.5]\n"), HasSubstr("expected a list of 2 numbers"));
  // A start probability rate * dt above 1 a step.
  EXPECT_THAT(error_of("faults:\n  dropout_burst_rate: 150\n"),
              HasSubstr("key 'faults.dropout_burst_rate': value '150' is outside [0, 100]"));
  EXPECT_THAT(error_of("faults:\n  velocity_bias_j: [0.1, .nan, 0]\n"),
              HasSubstr("key 'faults.velocity_bias_j'"));
  EXPECT_THAT(error_of("faults:\n  delay: 0.1\n"), HasSubstr("unknown key 'faults.delay'"));
  EXPECT_THAT(error_of("faults:\n  range_outage: [30, 10]\n"),
              HasSubstr("user.yaml:2: key 'faults.range_outage': value [30, 10] must be ordered [start, end]"));
  EXPECT_THAT(error_of("faults:\n  speed_scale_i: 0\n"),
              HasSubstr("key 'faults.speed_scale_i': value '0' is outside [0.1, 10]"));
  EXPECT_THAT(error_of("faults:\n  range_scale: .inf\n"),
              HasSubstr("key 'faults.range_scale': value '.inf' is not a finite number"));
  EXPECT_THAT(error_of("faults:\n  scale_walk_std: -0.01\n"), HasSubstr("key 'faults.scale_walk_std'"));
  EXPECT_EQ(error_of("faults:\n  range_delay: 0.2\n  nlos_bias: [0.5, 0.5]\n"), "");
}

// --- the estimator copes -------------------------------------------------------------------

std::string read_text(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot open " + path);
  std::string s;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, n);
  std::fclose(f);
  return s;
}

// The shipped moderate fault configs (and none, for reference; and the severe delays on a
// fusion horizon as long as the delay): over six fixed seeds of the
// random baseline (the cheaper controller, same estimator), at least five converge on every
// axis and the pooled position RMSE over the last 5 s stays below 0.4 m (the fault-free
// campaign's is about 0.1 m; the convergence threshold 0.5 m). The severe NLOS config without
// the gate (nlos-long-nogate.yaml) fails this: 2 of 4 trials converge in its campaign.
class ModerateFault : public ::testing::TestWithParam<const char*> {};

TEST_P(ModerateFault, EstimatorStillConverges) {
  const std::string name = GetParam();
  const std::string path = std::string(OBSLOC_SOURCE_DIR) + "/configs/faults/" + name;
  const LoadedConfig loaded = name.empty() ? load_config(std::nullopt)
                                           : load_config_text(read_text(path), path);
  ASSERT_EQ(name.empty(), !loaded.config.sim.faults.any() && loaded.config.sim.range_period_steps == 1);
  const int seeds = 6;
  const std::vector<TrialResult> results = fixed_seed_trials(loaded, seeds);
  const int converged = converged_trials(results);
  double sq = 0.0;
  for (const TrialResult& r : results) {
    sq += std::pow(r.metrics.axis[0].rmse_last, 2) + std::pow(r.metrics.axis[1].rmse_last, 2);
  }
  const double rmse = std::sqrt(sq / seeds);
  RecordProperty("position_rmse_m", std::to_string(rmse));
  EXPECT_GE(converged, seeds - 1) << name;
  EXPECT_LT(rmse, 0.4) << name;
}

INSTANTIATE_TEST_SUITE_P(Faults, ModerateFault,
                         ::testing::Values("", "dropout-20.yaml", "nlos-short.yaml", "rate-10hz.yaml",
                                           "range-delay-50ms.yaml", "odometry-delay-50ms.yaml",
                                           "velocity-bias-0.05.yaml", "nlos-short-norestart.yaml",
                                           "range-delay-200ms-fused.yaml",
                                           "odometry-delay-200ms-fused.yaml"));

}  // namespace
}  // namespace obsloc
