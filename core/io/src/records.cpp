// Building records from the simulator, the estimator and the task.
#include "obsloc/io/records.hpp"

#include <cmath>

#include "obsloc/control/task.hpp"
#include "obsloc/io/channels.hpp"

namespace obsloc {

std::int64_t step_utime(std::int64_t step, double dt) {
  return std::llround(static_cast<double>(step) * dt * 1e6);
}

TruthRecord truth_record(std::int64_t utime, const Simulator& sim) {
  return TruthRecord{utime, sim.relative_truth(), sim.pose_i(), sim.pose_j()};
}

TruthRecord truth_record(std::int64_t utime, const Pose& pose_i, const Pose& pose_j) {
  return TruthRecord{utime, relative_state(pose_i, pose_j), pose_i, pose_j};
}

EstimateRecord estimate_record(const EstimatorRunner& runner) {
  return EstimateRecord{runner.utime(), runner.state(), runner.covariance(), runner.last_update(),
                        runner.hypotheses()};
}

OdometryRecord odometry_record(std::int64_t utime, int robot, const Measurements& m) {
  const int base = robot == 0 ? kVix : kVjx;
  return OdometryRecord{utime, robot, m.velocities[base], m.velocities[base + 1],
                        m.velocities[base + 2], robot == 0 ? m.height_i : m.height_j};
}

ReferenceRecord reference_record(std::int64_t utime, const Task& task, double t) {
  return ReferenceRecord{utime, task.reference(t), task.weight()};
}

namespace channel {

std::string odometry(int robot) {
  if (robot == 0) return kOdometryI;
  if (robot == 1) return kOdometryJ;
  return std::string(kOdometryJ) + std::to_string(robot);
}

std::string of(const OdometryRecord& r) { return odometry(r.robot); }

}  // namespace channel

}  // namespace obsloc
