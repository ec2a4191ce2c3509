// The two-robot simulator: world-frame truth driven by commanded horizontal-frame
// velocities, and the noisy odometry and range measurements the estimator sees.
#pragma once

#include <cstdint>
#include <string>

#include "obsloc/config/defaults.hpp"
#include "obsloc/sim/faults.hpp"
#include "obsloc/model/measurements.hpp"
#include "obsloc/model/rng.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

// One robot's world pose.
struct Pose {
  double x = 0.0;       // m
  double y = 0.0;       // m
  double yaw = 0.0;     // rad (not wrapped: the truth integrates continuously)
  double height = 0.0;  // m
};

// The `sim:` section of default.yaml (and trial.dt, the faults: section).
struct SimParams {
  double dt = defaults::trial::dt;                                  // s
  // m/s, odometry noise per axis (std)
  double velocity_noise_std = defaults::sim::velocity_noise_std;
  double yaw_rate_noise_std = defaults::sim::yaw_rate_noise_std;  // rad/s (std)
  double range_noise_std = defaults::sim::range_noise_std;        // m (std)
  int range_period_steps = defaults::sim::range_period_steps;     // a range every this many steps
  double height_i = defaults::sim::height_i;                      // m
  double height_j = defaults::sim::height_j;                      // m
  // m: world x, y in [-w, w]
  double init_position_half_width = defaults::sim::init_position_half_width;
  double init_yaw_half_width = defaults::sim::init_yaw_half_width;  // rad: initial yaws in [-w, w]
  // M robots (2: the pair; more: SwarmSimulator) and the pairs sharing the range slots
  int robots = defaults::sim::robots;
  std::string range_pairs = defaults::sim::range_pairs;  // "all" or "star"
  // sensor faults (all off by default)
  FaultParams faults;
};

class Simulator {
 public:
  // Initial truth drawn from the trial seed's truth stream (paper section 4.1).
  Simulator(const SimParams& params, std::uint64_t trial_seed);
  // Given initial truth; noise from the trial seed's noise stream.
  Simulator(const SimParams& params, const Pose& pose_i, const Pose& pose_j,
            std::uint64_t trial_seed);

  // Flies both robots for one step at the commanded velocities; returns the measurements
  // taken over that step (velocities) and at its end (range, heights), as the estimator
  // receives them: after the configured faults (dropped, biased, delayed; faults.hpp).
  Measurements step(const Input& command);

  State relative_truth() const;  // [x_ij, y_ij, psi_ij wrapped]
  double true_distance() const;  // eq. 2 on the truth
  const Pose& pose_i() const { return pose_i_; }
  const Pose& pose_j() const { return pose_j_; }
  std::int64_t step_index() const { return step_; }
  double time() const { return static_cast<double>(step_) * params_.dt; }
  const SimParams& params() const { return params_; }
  const FaultInjector& faults() const { return faults_; }

 private:
  SimParams params_;
  Pose pose_i_, pose_j_;
  Rng noise_;
  FaultInjector faults_;
  std::int64_t step_ = 0;
};

// The true relative state of j in i's horizontal frame.
State relative_state(const Pose& i, const Pose& j);

}  // namespace obsloc
