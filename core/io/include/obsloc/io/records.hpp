// What each obsloc channel carries, as plain values (lcmtypes/README.md lists the channels).
// The trial, replay and the live nodes build and read these; only io turns them into the
// generated LCM messages and back, so no layer above io sees an LCM type.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "obsloc/control/controller.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/estimation/measurement.hpp"
#include "obsloc/model/measurements.hpp"
#include "obsloc/model/types.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {

class Task;

// TRIAL_META: what produced a run, once at its start.
struct RunMeta {
  std::int64_t utime = 0;
  std::string controller;      // "nmpc", "random", "replay", ...
  std::int64_t seed = 0;
  int trial = -1;              // index within a campaign (-1: a single run)
  std::string scenario;        // task.scenario
  std::string obsloc_version;  // version and git revision
  std::string config_yaml;     // the whole configuration used
};

// ODOMETRY_I / ODOMETRY_J: one robot's measured body velocity, yaw rate and height.
struct OdometryRecord {
  std::int64_t utime = 0;
  int robot = 0;  // 0 = robot i (the estimating robot), 1 = robot j
  double vx = 0.0, vy = 0.0, yaw_rate = 0.0, height = 0.0;  // m/s, m/s, rad/s, m
};

// RANGE: one UWB range between two robots.
struct RangeRecord {
  std::int64_t utime = 0;
  int from_robot = 0, to_robot = 1;
  double range = 0.0;  // m
};

// GROUND_TRUTH: the relative truth [x, y, psi wrapped] and both world poses.
struct TruthRecord {
  std::int64_t utime = 0;
  State relative = State::Zero();
  Pose pose_i, pose_j;
};

// RELATIVE_ESTIMATE: the estimator's state, covariance and last range update.
struct EstimateRecord {
  std::int64_t utime = 0;
  State x = State::Zero();
  Covariance P = Covariance::Zero();
  MeasurementUpdate update;  // innovation_variance is not carried on the bus
  int hypotheses = 1;
};

// VELOCITY_COMMAND: u = [vix, viy, ri, vjx, vjy, rj].
struct CommandRecord {
  std::int64_t utime = 0;
  Input u = Input::Zero();
};

// CONTROLLER_STATUS: one step's solve.
struct StatusRecord {
  std::int64_t utime = 0;
  std::string controller;
  ControllerStatus status;
};

// FORMATION_REFERENCE: the task's reference relative position and weight (0 = no task).
struct ReferenceRecord {
  std::int64_t utime = 0;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();  // m
  double weight = 0.0;
};

// Microseconds of step `step` on a grid of `dt` seconds: llround(step * dt * 1e6).
std::int64_t step_utime(std::int64_t step, double dt);

// A UWB range above this (m) is impossible: the bus, the log and CSV readers reject it.
inline constexpr double kMaxRange = 1e5;

// --- Building ------------------------------------------------------------------------------
TruthRecord truth_record(std::int64_t utime, const Simulator& sim);
TruthRecord truth_record(std::int64_t utime, const Pose& pose_i, const Pose& pose_j);
// The runner's current estimate, with its last advance()'s range update.
EstimateRecord estimate_record(const EstimatorRunner& runner);
// robot 0 = i, 1 = j: that robot's part of the measured velocities and its height.
OdometryRecord odometry_record(std::int64_t utime, int robot, const Measurements& m);
ReferenceRecord reference_record(std::int64_t utime, const Task& task, double t);

}  // namespace obsloc
