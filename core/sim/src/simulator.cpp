// World-frame integration of both robots, measurement noise, then the injected faults.
#include "obsloc/sim/simulator.hpp"

#include <algorithm>
#include <cmath>

#include "obsloc/model/angles.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/rotation.hpp"

#include "flight.hpp"

namespace obsloc {

using flight::draw_pose;
using flight::fly;

Simulator::Simulator(const SimParams& params, std::uint64_t trial_seed)
    : params_(params),
      noise_(make_rng(trial_seed, RngStream::kSensorNoise)),
      faults_(params.faults, params.dt, trial_seed) {
  Rng truth = make_rng(trial_seed, RngStream::kInitialTruth);
  pose_i_ = draw_pose(truth, params, params.height_i);
  pose_j_ = draw_pose(truth, params, params.height_j);
}

Simulator::Simulator(const SimParams& params, const Pose& pose_i, const Pose& pose_j,
                     std::uint64_t trial_seed)
    : params_(params),
      pose_i_(pose_i),
      pose_j_(pose_j),
      noise_(make_rng(trial_seed, RngStream::kSensorNoise)),
      faults_(params.faults, params.dt, trial_seed) {}

Measurements Simulator::step(const Input& u) {
  fly(pose_i_, u[kVix], u[kViy], u[kRi], params_.dt);
  fly(pose_j_, u[kVjx], u[kVjy], u[kRj], params_.dt);
  ++step_;

  Measurements m;
  // The noise is drawn every step in a fixed order, whatever the range rate, so that two
  // controllers flying the same trial see the same noise sequences.
  for (int k = 0; k < 6; ++k) {
    const bool yaw = (k == kRi || k == kRj);
    m.velocities[k] = u[k] + noise_.normal(yaw ? params_.yaw_rate_noise_std
                                               : params_.velocity_noise_std);
  }
  const double range_noise = noise_.normal(params_.range_noise_std);
  m.height_i = pose_i_.height;
  m.height_j = pose_j_.height;
  m.has_range = (step_ % params_.range_period_steps) == 0;
  if (m.has_range) m.range = std::max(0.0, true_distance() + range_noise);
  m.velocities_step = step_;
  m.range_step = step_;
  return faults_.apply(m);
}

State relative_state(const Pose& i, const Pose& j) {
  const Eigen::Vector2d p = Rotation2d(i.yaw).unrotate(j.x - i.x, j.y - i.y);  // R(yaw_i)^T (p_j - p_i)
  return State(p[0], p[1], wrap_angle(j.yaw - i.yaw));
}

State Simulator::relative_truth() const { return relative_state(pose_i_, pose_j_); }

double Simulator::true_distance() const {
  return range_model(relative_truth(), pose_j_.height - pose_i_.height);
}

}  // namespace obsloc
