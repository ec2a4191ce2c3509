// World-frame integration of M robots, their odometry noise and the shared ranges.
#include "obsloc/sim/swarm_simulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "flight.hpp"

namespace obsloc {

SwarmSimulator::SwarmSimulator(const SimParams& params, int robots, const RangeSchedule& schedule,
                               double min_separation, std::uint64_t trial_seed)
    : params_(params), schedule_(schedule), noise_(make_rng(trial_seed, RngStream::kSensorNoise)) {
  if (robots < 2 || robots > kMaxRobots) throw std::invalid_argument("swarm: robots out of range");
  for (const RobotPair& p : schedule_.pairs()) {
    if (p.a < 0 || p.b >= robots || p.a >= p.b) throw std::invalid_argument("swarm: bad range pair");
  }
  Rng truth = make_rng(trial_seed, RngStream::kInitialTruth);
  poses_.push_back(flight::draw_pose(truth, params, params.height_i));
  constexpr int kMaxDraws = 10000;
  for (int k = 1; k < robots; ++k) {
    for (int draw = 0;; ++draw) {
      const Pose p = flight::draw_pose(truth, params, params.height_j);
      const bool apart = robots == 2 || std::all_of(poses_.begin(), poses_.end(), [&](const Pose& q) {
        return std::hypot(p.x - q.x, p.y - q.y) >= min_separation;
      });
      if (apart) {
        poses_.push_back(p);
        break;
      }
      if (draw == kMaxDraws) throw std::invalid_argument("swarm: cannot place the robots apart");
    }
  }
}

SwarmMeasurements SwarmSimulator::step(const std::vector<BodyVelocity>& commands) {
  if (commands.size() != poses_.size()) throw std::invalid_argument("swarm: one command per robot");
  for (std::size_t r = 0; r < poses_.size(); ++r) {
    flight::fly(poses_[r], commands[r][0], commands[r][1], commands[r][2], params_.dt);
  }
  ++step_;
  SwarmMeasurements m;
  m.velocities.resize(poses_.size());
  m.heights.resize(poses_.size());
  for (std::size_t r = 0; r < poses_.size(); ++r) {
    for (int c = 0; c < 3; ++c) {
      m.velocities[r][c] =
          commands[r][c] + noise_.normal(c == 2 ? params_.yaw_rate_noise_std : params_.velocity_noise_std);
    }
    m.heights[r] = poses_[r].height;
  }
  const double range_noise = noise_.normal(params_.range_noise_std);
  m.range_pair = schedule_.at(step_);
  if (m.range_pair) m.range = std::max(0.0, true_range(*m.range_pair) + range_noise);
  return m;
}

State SwarmSimulator::relative_truth(int k) const { return relative_state(poses_[0], poses_[static_cast<std::size_t>(k)]); }

double SwarmSimulator::true_range(const RobotPair& pair) const {
  const Pose& a = poses_[static_cast<std::size_t>(pair.a)];
  const Pose& b = poses_[static_cast<std::size_t>(pair.b)];
  return std::sqrt((b.x - a.x) * (b.x - a.x) + (b.y - a.y) * (b.y - a.y) +
                   (b.height - a.height) * (b.height - a.height));
}

}  // namespace obsloc
