// obsloc's records as LCM messages and back, and the checks on received messages.
#include "lcm_messages.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "obsloc/model/swarm.hpp"

namespace obsloc {
namespace {

void fill_pose(double out[4], const Pose& p) {
  out[0] = p.x;
  out[1] = p.y;
  out[2] = p.yaw;
  out[3] = p.height;
}

Pose pose_of(const double in[4]) { return Pose{in[0], in[1], in[2], in[3]}; }

bool finite(double v) { return std::isfinite(v); }

std::string check_utime(std::int64_t utime) {
  return utime < 0 ? "negative utime" : "";
}

}  // namespace

trial_meta_t to_message(const RunMeta& r) {
  trial_meta_t m{};
  m.utime = r.utime;
  m.controller = r.controller;
  m.seed = r.seed;
  m.trial = r.trial;
  m.scenario = r.scenario;
  m.obsloc_version = r.obsloc_version;
  m.config_yaml = r.config_yaml;
  return m;
}

odometry_t to_message(const OdometryRecord& r) {
  odometry_t m{};
  m.utime = r.utime;
  m.robot = static_cast<std::int8_t>(r.robot);
  m.vx = r.vx;
  m.vy = r.vy;
  m.yaw_rate = r.yaw_rate;
  m.height = r.height;
  return m;
}

range_t to_message(const RangeRecord& r) {
  range_t m{};
  m.utime = r.utime;
  m.from_robot = static_cast<std::int8_t>(r.from_robot);
  m.to_robot = static_cast<std::int8_t>(r.to_robot);
  m.range = r.range;
  return m;
}

ground_truth_t to_message(const TruthRecord& r) {
  ground_truth_t m{};
  m.utime = r.utime;
  m.x = r.relative[0];
  m.y = r.relative[1];
  m.psi = r.relative[2];
  fill_pose(m.pose_i, r.pose_i);
  fill_pose(m.pose_j, r.pose_j);
  return m;
}

relative_estimate_t to_message(const EstimateRecord& r) {
  relative_estimate_t m{};
  m.utime = r.utime;
  m.x = r.x[0];
  m.y = r.x[1];
  m.psi = r.x[2];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m.covariance[i][j] = r.P(i, j);
  m.range_used = r.update.used;
  m.range_gated = r.update.gated;
  m.innovation = r.update.innovation;
  m.nis = r.update.nis;
  m.hypotheses = r.hypotheses;
  return m;
}

velocity_command_t to_message(const CommandRecord& r) {
  velocity_command_t m{};
  m.utime = r.utime;
  m.vi[0] = r.u[kVix];
  m.vi[1] = r.u[kViy];
  m.ri = r.u[kRi];
  m.vj[0] = r.u[kVjx];
  m.vj[1] = r.u[kVjy];
  m.rj = r.u[kRj];
  return m;
}

controller_status_t to_message(const StatusRecord& r) {
  const ControllerStatus& s = r.status;
  controller_status_t m{};
  m.utime = r.utime;
  m.controller = r.controller;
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

formation_reference_t to_message(const ReferenceRecord& r) {
  formation_reference_t m{};
  m.utime = r.utime;
  m.x = r.p[0];
  m.y = r.p[1];
  m.weight = r.weight;
  return m;
}

swarm_estimate_t to_message(const SwarmEstimateRecord& r) {
  swarm_estimate_t m{};
  m.utime = r.utime;
  m.estimator = r.estimator;
  m.followers = static_cast<std::int8_t>(r.followers.size());
  for (const FollowerEstimate& f : r.followers) {
    m.robot.push_back(static_cast<std::int8_t>(f.robot));
    m.x.push_back(f.x[0]);
    m.y.push_back(f.x[1]);
    m.psi.push_back(f.x[2]);
    std::vector<double> cov(9);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) cov[static_cast<std::size_t>(3 * i + j)] = f.P(i, j);
    m.covariance.push_back(cov);
    m.hypotheses.push_back(f.hypotheses);
    m.joined.push_back(f.joined);
  }
  return m;
}

swarm_truth_t to_message(const SwarmTruthRecord& r) {
  swarm_truth_t m{};
  m.utime = r.utime;
  m.robots = static_cast<std::int8_t>(r.poses.size());
  for (const Pose& p : r.poses) m.pose.push_back({p.x, p.y, p.yaw, p.height});
  m.followers = static_cast<std::int8_t>(r.relative.size());
  for (const State& x : r.relative) {
    m.x.push_back(x[0]);
    m.y.push_back(x[1]);
    m.psi.push_back(x[2]);
  }
  return m;
}

swarm_command_t to_message(const SwarmCommandRecord& r) {
  swarm_command_t m{};
  m.utime = r.utime;
  m.controller = r.controller;
  m.robots = static_cast<std::int8_t>(r.velocity.size());
  for (const BodyVelocity& v : r.velocity) m.velocity.push_back({v[0], v[1], v[2]});
  return m;
}

SwarmEstimateRecord to_record(const swarm_estimate_t& m) {
  SwarmEstimateRecord r;
  r.utime = m.utime;
  r.estimator = m.estimator;
  for (std::size_t k = 0; k < static_cast<std::size_t>(m.followers); ++k) {
    FollowerEstimate f;
    f.robot = m.robot[k];
    f.x = State(m.x[k], m.y[k], m.psi[k]);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) f.P(i, j) = m.covariance[k][static_cast<std::size_t>(3 * i + j)];
    f.hypotheses = m.hypotheses[k];
    f.joined = m.joined[k];
    r.followers.push_back(f);
  }
  return r;
}

SwarmTruthRecord to_record(const swarm_truth_t& m) {
  SwarmTruthRecord r;
  r.utime = m.utime;
  for (const auto& p : m.pose) r.poses.push_back(Pose{p[0], p[1], p[2], p[3]});
  for (std::size_t k = 0; k < static_cast<std::size_t>(m.followers); ++k) {
    r.relative.push_back(State(m.x[k], m.y[k], m.psi[k]));
  }
  return r;
}

SwarmCommandRecord to_record(const swarm_command_t& m) {
  SwarmCommandRecord r;
  r.utime = m.utime;
  r.controller = m.controller;
  for (const auto& v : m.velocity) r.velocity.push_back(BodyVelocity(v[0], v[1], v[2]));
  return r;
}

RunMeta to_record(const trial_meta_t& m) {
  return RunMeta{m.utime, m.controller, m.seed, m.trial, m.scenario, m.obsloc_version,
                 m.config_yaml};
}

OdometryRecord to_record(const odometry_t& m) {
  return OdometryRecord{m.utime, m.robot, m.vx, m.vy, m.yaw_rate, m.height};
}

RangeRecord to_record(const range_t& m) {
  return RangeRecord{m.utime, m.from_robot, m.to_robot, m.range};
}

TruthRecord to_record(const ground_truth_t& m) {
  return TruthRecord{m.utime, State(m.x, m.y, m.psi), pose_of(m.pose_i), pose_of(m.pose_j)};
}

EstimateRecord to_record(const relative_estimate_t& m) {
  EstimateRecord r;
  r.utime = m.utime;
  r.x = State(m.x, m.y, m.psi);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.P(i, j) = m.covariance[i][j];
  r.update.used = m.range_used;
  r.update.gated = m.range_gated;
  r.update.innovation = m.innovation;
  r.update.nis = m.nis;
  r.hypotheses = m.hypotheses;
  return r;
}

CommandRecord to_record(const velocity_command_t& m) {
  CommandRecord r;
  r.utime = m.utime;
  r.u << m.vi[0], m.vi[1], m.ri, m.vj[0], m.vj[1], m.rj;
  return r;
}

StatusRecord to_record(const controller_status_t& m) {
  StatusRecord r;
  r.utime = m.utime;
  r.controller = m.controller;
  ControllerStatus& s = r.status;
  s.solve_ms = m.solve_ms;
  s.iterations = m.iterations;
  s.cost = m.cost;
  s.cost_observability = m.cost_observability;
  s.f_O = m.f_O;
  s.termination = m.termination;
  s.fallback = m.fallback;
  s.solver_failures = m.solver_failures;
  s.max_violation_dynamics = m.max_violation_dynamics;
  s.max_violation_d_safe = m.max_violation_d_safe;
  s.max_violation_position = m.max_violation_position;
  return r;
}

ReferenceRecord to_record(const formation_reference_t& m) {
  return ReferenceRecord{m.utime, Eigen::Vector2d(m.x, m.y), m.weight};
}

std::string invalid_reason(const odometry_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (m.robot < 0 || m.robot >= kMaxRobots) return "robot id not in 0..7";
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
  const int a = std::min(m.from_robot, m.to_robot), b = std::max(m.from_robot, m.to_robot);
  if (a < 0 || b >= kMaxRobots || a == b) return "range not between two robots 0..7";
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

namespace obsloc {

std::string invalid_reason(const swarm_estimate_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (m.followers < 1 || m.followers >= kMaxRobots) return "follower count not in 1..7";
  for (std::size_t k = 0; k < static_cast<std::size_t>(m.followers); ++k) {
    if (m.robot[k] < 1 || m.robot[k] >= kMaxRobots) return "follower id not in 1..7";
    if (!finite(m.x[k]) || !finite(m.y[k]) || !finite(m.psi[k])) return "non-finite state";
    for (double v : m.covariance[k])
      if (!finite(v)) return "non-finite covariance";
    if (m.hypotheses[k] < 0) return "negative hypothesis count";
  }
  return "";
}

std::string invalid_reason(const swarm_truth_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (m.robots < 2 || m.robots > kMaxRobots || m.followers != m.robots - 1) {
    return "robot count not in 2..8 or followers not robots - 1";
  }
  for (const auto& p : m.pose)
    for (double v : p)
      if (!finite(v)) return "non-finite pose";
  for (std::size_t k = 0; k < static_cast<std::size_t>(m.followers); ++k) {
    if (!finite(m.x[k]) || !finite(m.y[k]) || !finite(m.psi[k])) return "non-finite relative truth";
  }
  return "";
}

std::string invalid_reason(const swarm_command_t& m) {
  if (auto r = check_utime(m.utime); !r.empty()) return r;
  if (m.robots < 2 || m.robots > kMaxRobots) return "robot count not in 2..8";
  for (const auto& v : m.velocity)
    for (double c : v)
      if (!finite(c)) return "non-finite command";
  return "";
}

}  // namespace obsloc
