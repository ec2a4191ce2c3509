// Private to sim: how a robot's initial pose is drawn (paper section 4.1) and how it flies
// one step, shared by the pair simulator and the swarm simulator.
#pragma once

#include "obsloc/model/rng.hpp"
#include "obsloc/model/rotation.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc::flight {

// World x, y uniform in [-w, w], yaw uniform in [-w_yaw, w_yaw], at the given height.
inline Pose draw_pose(Rng& rng, const SimParams& p, double height) {
  Pose pose;
  pose.x = rng.uniform(-p.init_position_half_width, p.init_position_half_width);
  pose.y = rng.uniform(-p.init_position_half_width, p.init_position_half_width);
  pose.yaw = rng.uniform(-p.init_yaw_half_width, p.init_yaw_half_width);
  pose.height = height;
  return pose;
}

// Exact for constant velocity and zero yaw rate; first order in the yaw rate otherwise.
inline void fly(Pose& pose, double vx, double vy, double r, double dt) {
  const Eigen::Vector2d v_world = Rotation2d(pose.yaw).rotate(vx, vy);
  pose.x += v_world[0] * dt;
  pose.y += v_world[1] * dt;
  pose.yaw += r * dt;
}

}  // namespace obsloc::flight
