// Message builders and validators shared by the trial runner, the live nodes and replay.
#include "obsloc/io/messages.hpp"

#include <cmath>

namespace obsloc {
namespace {

void fill_pose(double out[4], const Pose& p) {
  out[0] = p.x;
  out[1] = p.y;
  out[2] = p.yaw;
  out[3] = p.height;
}

bool finite(double v) { return std::isfinite(v); }

std::string check_utime(std::int64_t utime) {
  return utime < 0 ? "negative utime" : "";
}

}  // namespace

std::int64_t step_utime(std::int64_t step, double dt) {
  return std::llround(static_cast<double>(step) * dt * 1e6);
}

ground_truth_t truth_message(std::int64_t utime, const Simulator& sim) {
  ground_truth_t m{};
  m.utime = utime;
  const State t = sim.relative_truth();
  m.x = t[0];
  m.y = t[1];
  m.psi = t[2];
  fill_pose(m.pose_i, sim.pose_i());
  fill_pose(m.pose_j, sim.pose_j());
  return m;
}

ground_truth_t truth_message(std::int64_t utime, const Pose& pose_i, const Pose& pose_j) {
  ground_truth_t m{};
  m.utime = utime;
  const State t = relative_state(pose_i, pose_j);
  m.x = t[0];
  m.y = t[1];
  m.psi = t[2];
  fill_pose(m.pose_i, pose_i);
  fill_pose(m.pose_j, pose_j);
  return m;
}

relative_estimate_t estimate_message(const EstimatorRunner& runner) {
  return estimate_message(runner.utime(), runner.state(), runner.covariance(), runner.hypotheses(),
                          runner.last_update());
}

relative_estimate_t estimate_message(std::int64_t utime, const State& x, const Covariance& P,
                                     int hypotheses, const MeasurementUpdate& update) {
  relative_estimate_t m{};
  m.utime = utime;
  m.x = x[0];
  m.y = x[1];
  m.psi = x[2];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.covariance[r][c] = P(r, c);
  m.range_used = update.used;
  m.range_gated = update.gated;
  m.innovation = update.innovation;
  m.nis = update.nis;
  m.hypotheses = hypotheses;
  return m;
}

odometry_t odometry_message(std::int64_t utime, int robot, const Measurements& m) {
  const int base = robot == 0 ? kVix : kVjx;
  return odometry_message(utime, robot, m.velocities[base], m.velocities[base + 1],
                          m.velocities[base + 2], robot == 0 ? m.height_i : m.height_j);
}

odometry_t odometry_message(std::int64_t utime, int robot, double vx, double vy, double yaw_rate,
                            double height) {
  odometry_t o{};
  o.utime = utime;
  o.robot = static_cast<std::int8_t>(robot);
  o.vx = vx;
  o.vy = vy;
  o.yaw_rate = yaw_rate;
  o.height = height;
  return o;
}

range_t range_message(std::int64_t utime, double range) {
  range_t r{};
  r.utime = utime;
  r.from_robot = 0;
  r.to_robot = 1;
  r.range = range;
  return r;
}

velocity_command_t command_message(std::int64_t utime, const Input& u) {
  velocity_command_t cmd{};
  cmd.utime = utime;
  cmd.vi[0] = u[kVix];
  cmd.vi[1] = u[kViy];
  cmd.ri = u[kRi];
  cmd.vj[0] = u[kVjx];
  cmd.vj[1] = u[kVjy];
  cmd.rj = u[kRj];
  return cmd;
}

Input command_input(const velocity_command_t& m) {
  Input u;
  u << m.vi[0], m.vi[1], m.ri, m.vj[0], m.vj[1], m.rj;
  return u;
}

controller_status_t status_message(std::int64_t utime, const std::string& name,
                                   const ControllerStatus& s) {
  controller_status_t m{};
  m.utime = utime;
  m.controller = name;
  m.solve_ms = s.solve_ms;
  m.iterations = s.iterations;
  m.cost = s.cost;
  m.cost_observability = s.cost_observability;
  m.f_O = s.f_O;
  m.termination = s.termination;
  m.fallback = s.fallback;
  m.solver_failures = s.solver_failures;
  m.max_violation_dynamics = s.max_violation_dynamics;
  m.max_violation_d_safe = s.max_violation_d_safe;
  m.max_violation_position = s.max_violation_position;
  return m;
}

formation_reference_t reference_message(std::int64_t utime, const Task& task, double t) {
  formation_reference_t ref{};
  ref.utime = utime;
  const Eigen::Vector2d p = task.reference(t);
  ref.x = p[0];
  ref.y = p[1];
  ref.weight = task.weight();
  return ref;
}

std::string invalid_reason(const odometry_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (m.robot != 0 && m.robot != 1) return "robot is neither 0 (i) nor 1 (j)";
  if (!finite(m.vx) || !finite(m.vy)) return "non-finite velocity";
  if (!finite(m.yaw_rate)) return "non-finite yaw rate";
  if (!finite(m.height)) return "non-finite height";
  return "";
}

std::string invalid_reason(const range_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (!finite(m.range)) return "non-finite range";
  if (m.range < 0.0) return "negative range";
  if (m.range > kMaxRange) return "range above 100 km (impossible)";
  const bool pair = (m.from_robot == 0 && m.to_robot == 1) || (m.from_robot == 1 && m.to_robot == 0);
  if (!pair) return "range not between robots 0 and 1";
  return "";
}

std::string invalid_reason(const velocity_command_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  for (double v : {m.vi[0], m.vi[1], m.ri, m.vj[0], m.vj[1], m.rj})
    if (!finite(v)) return "non-finite command";
  return "";
}

std::string invalid_reason(const relative_estimate_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (!finite(m.x) || !finite(m.y) || !finite(m.psi)) return "non-finite state";
  for (const auto& row : m.covariance)
    for (double v : row)
      if (!finite(v)) return "non-finite covariance";
  if (m.hypotheses < 0) return "negative hypothesis count";
  return "";
}

std::string invalid_reason(const formation_reference_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (!finite(m.x) || !finite(m.y)) return "non-finite reference";
  if (!finite(m.weight) || m.weight < 0.0) return "weight not finite and >= 0";
  return "";
}

std::string invalid_reason(const ground_truth_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (!finite(m.x) || !finite(m.y) || !finite(m.psi)) return "non-finite relative truth";
  for (int k = 0; k < 4; ++k)
    if (!finite(m.pose_i[k]) || !finite(m.pose_j[k])) return "non-finite pose";
  return "";
}

}  // namespace obsloc
