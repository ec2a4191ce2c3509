// The swarm's live nodes over LCM.
#include "obsloc/app/swarm_live_nodes.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "live_node_parts.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/estimation/joint_swarm_estimator.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "swarm_prediction.hpp"

namespace obsloc {

using live::MessageTime;
using live::seconds_of;
using live::subscribe;
using live::wall;

namespace {

int swarm_size(const Config& cfg, const char* node) {
  const int m = cfg.sim.robots;
  if (m < 3 || m > kMaxRobots) {
    throw std::invalid_argument(fmt::format("swarm {} node: sim.robots = {}, a swarm needs 3..{} "
                                            "(2 is the pair's node)", node, m, kMaxRobots));
  }
  return m;
}

std::size_t index(int robot) { return static_cast<std::size_t>(robot); }

}  // namespace

// --- Simulator ---------------------------------------------------------------------------

SwarmSimNode::SwarmSimNode(LcmBus& bus, const LoadedConfig& config, const SimNodeOptions& options)
    : bus_(bus),
      config_(config),
      options_(options),
      robots_(swarm_size(config.config, "sim")),
      held_(static_cast<std::size_t>(robots_), BodyVelocity::Zero()) {
  const Config& cfg = config_.config;
  if (cfg.sim.faults.any()) throw std::invalid_argument("sim.robots > 2: sensor faults are the pair's only");
  if (options.relative_yaw) throw std::invalid_argument("sim.robots > 2: --relative-yaw is the pair's example");
  if (!(options.speed > 0.0)) throw std::invalid_argument("sim node: speed must be > 0");
  const RangeSchedule schedule(ranging_pairs(robots_, cfg.sim.range_pairs), cfg.sim.range_period_steps);
  sim_ = std::make_unique<SwarmSimulator>(cfg.sim, robots_, schedule, cfg.nmpc.d_safe, options.seed);
  if (options.duration) total_steps_ = std::llround(*options.duration / cfg.trial.dt);
  subscriptions_.push_back(
      subscribe(bus_, channel::kSwarmCommand, counts_, this, &SwarmSimNode::on_command));
}

// The bus outlives the node: its handlers must not point at a destroyed node.
SwarmSimNode::~SwarmSimNode() { subscriptions_.clear(); }

std::int64_t SwarmSimNode::utime() const { return step_utime(sim_->step_index(), config_.config.trial.dt); }
bool SwarmSimNode::finished() const { return total_steps_ >= 0 && steps_done() >= total_steps_; }

void SwarmSimNode::on_command(const SwarmCommandRecord& m, const std::string& channel) {
  if (static_cast<int>(m.velocity.size()) != robots_) {
    ++counts_.invalid[channel];  // a command for another swarm
    return;
  }
  if (held_utime_ >= 0 && m.utime < held_utime_ && held_utime_ - m.utime <= kClockResetUs) {
    ++counts_.stale[channel];  // overtaken by a newer command
    return;
  }
  held_ = m.velocity;
  held_utime_ = m.utime;
  ++counts_.received[channel];
}

void SwarmSimNode::start() {
  if (started_) return;
  started_ = true;
  live::publish_counted(bus_, counts_, run_meta(options_.meta_controller, options_.seed, -1, config_));
  const std::int64_t u = utime();
  for (int r = 0; r < robots_; ++r) {
    live::publish_counted(bus_, counts_, OdometryRecord{u, r, 0.0, 0.0, 0.0, sim_->poses()[index(r)].height});
  }
  live::publish_counted(bus_, counts_, swarm_truth_record(u, *sim_));
}

void SwarmSimNode::step() {
  if (!started_) start();
  if (!command_current()) ++steps_with_old_command_;
  const SwarmMeasurements m = sim_->step(held_);
  const std::int64_t u = utime();
  for (int r = 0; r < robots_; ++r) {
    const BodyVelocity& v = m.velocities[index(r)];
    live::publish_counted(bus_, counts_, OdometryRecord{u, r, v[0], v[1], v[2], m.heights[index(r)]});
  }
  if (m.range_pair) {
    live::publish_counted(bus_, counts_, RangeRecord{u, m.range_pair->a, m.range_pair->b, m.range});
    ++ranges_;
  }
  live::publish_counted(bus_, counts_, swarm_truth_record(u, *sim_));
}

void SwarmSimNode::run(const StopFlag& stop) {
  const auto wall0 = WallClock::now();
  start();
  live::PacedLoop loop;
  loop.tick_s = config_.config.trial.dt / options_.speed;
  loop.lockstep = options_.lockstep;
  loop.lockstep_timeout_s = options_.lockstep_timeout_s;
  loop.run(bus_, stop, [this] { return finished(); }, [this] { return command_current(); },
           [this] { step(); });
  lockstep_timeouts_ = loop.lockstep_timeouts;
  resyncs_ = loop.resyncs;
  wall_s_ = std::chrono::duration<double>(WallClock::now() - wall0).count();
}

nlohmann::ordered_json SwarmSimNode::report() const {
  nlohmann::ordered_json j;
  j["node"] = "sim";
  j["robots"] = robots_;
  j["range_pairs"] = config_.config.sim.range_pairs;
  j["steps"] = steps_done();
  const double sim_s = static_cast<double>(steps_done()) * config_.config.trial.dt;
  j["sim_time_s"] = sim_s;
  j["wall_s"] = wall_s_;
  j["speed_requested"] = options_.speed;
  j["speed_achieved"] = wall_s_ > 0.0 ? sim_s / wall_s_ : 0.0;
  j["lockstep"] = options_.lockstep;
  j["lockstep_timeouts"] = lockstep_timeouts_;
  j["steps_with_old_command"] = steps_with_old_command_;
  j["resyncs"] = resyncs_;
  j["ranges"] = ranges_;
  j["counts"] = counts_.to_json();
  return j;
}

// --- Estimator ---------------------------------------------------------------------------

SwarmEstimatorNode::SwarmEstimatorNode(LcmBus& bus, const Config& config,
                                       const EstimatorNodeOptions& options)
    : bus_(bus),
      config_(config),
      options_(options),
      robots_(swarm_size(config, "estimator")),
      velocity_(index(robots_), BodyVelocity::Zero()),
      height_(index(robots_), 0.0),
      pending_odometry_(index(robots_), false),
      held_odometry_(index(robots_), 0) {
  reset();
  for (int r = 0; r < robots_; ++r) {
    subscriptions_.push_back(
        subscribe(bus_, channel::odometry(r), counts_, this, &SwarmEstimatorNode::on_odometry));
  }
  subscriptions_.push_back(
      subscribe(bus_, channel::kRange, counts_, this, &SwarmEstimatorNode::on_range));
}

// The bus outlives the node: its handlers must not point at a destroyed node.
SwarmEstimatorNode::~SwarmEstimatorNode() { subscriptions_.clear(); }

void SwarmEstimatorNode::reset() {
  estimator_ = make_swarm_estimator(config_.estimator.swarm, robots_, config_.estimator, config_.ekf);
  last_.reset();
  std::fill(velocity_.begin(), velocity_.end(), BodyVelocity::Zero());
  std::fill(height_.begin(), height_.end(), 0.0);
  pending_.reset();
  std::fill(pending_odometry_.begin(), pending_odometry_.end(), false);
  pending_ranges_.clear();
  pending_range_values_.clear();
  last_range_.reset();
  in_outage_ = false;
}

bool SwarmEstimatorNode::admit(std::int64_t t, const std::string& channel) {
  const live::Admission a = live::admit_estimator_message(t, channel, pending_, last_,
                                                          clock_guard_, counts_, options_.log);
  if (a == live::Admission::kNewClock) {
    ++clock_resets_;
    reset();
  }
  return a != live::Admission::kDrop;
}

void SwarmEstimatorNode::open(std::int64_t t) {
  pending_ = t;
  std::fill(pending_odometry_.begin(), pending_odometry_.end(), false);
  pending_ranges_.clear();
  pending_range_values_.clear();
  opened_ = WallClock::now();
}

bool SwarmEstimatorNode::all_odometry_in() const {
  return std::all_of(pending_odometry_.begin(), pending_odometry_.end(), [](bool b) { return b; });
}

void SwarmEstimatorNode::on_odometry(const OdometryRecord& m, const std::string& channel) {
  if (m.robot < 0 || m.robot >= robots_ || channel != channel::odometry(m.robot)) {
    ++counts_.invalid[channel];  // robot field does not match the channel
    return;
  }
  if (!admit(m.utime, channel)) return;
  if (pending_ && m.utime > *pending_) close();
  if (!pending_) open(m.utime);
  const std::size_t r = index(m.robot);
  if (pending_odometry_[r]) {
    ++counts_.stale[channel];  // a second message for the same time: keep the first
    return;
  }
  velocity_[r] = BodyVelocity(m.vx, m.vy, m.yaw_rate);
  height_[r] = m.height;
  pending_odometry_[r] = true;
  if (all_odometry_in()) all_in_ = WallClock::now();
  ++counts_.received[channel];
  try_close();
}

void SwarmEstimatorNode::on_range(const RangeRecord& m, const std::string& channel) {
  const RobotPair pair{std::min(m.from_robot, m.to_robot), std::max(m.from_robot, m.to_robot)};
  if (pair.b >= robots_) {
    ++counts_.invalid[channel];  // a robot this swarm does not have
    return;
  }
  if (!admit(m.utime, channel)) return;
  if (pending_ && m.utime > *pending_) close();
  if (!pending_) open(m.utime);
  if (std::find(pending_ranges_.begin(), pending_ranges_.end(), pair) != pending_ranges_.end()) {
    ++counts_.stale[channel];  // this pair again for the same time: keep the first
    return;
  }
  pending_ranges_.push_back(pair);
  pending_range_values_.push_back(m.range);
  ++counts_.received[channel];
  try_close();
}

void SwarmEstimatorNode::try_close() {
  if (pending_ && all_odometry_in() && !pending_ranges_.empty()) close();
}

WallClock::time_point SwarmEstimatorNode::deadline() const {
  if (!pending_) return WallClock::time_point::max();
  return all_odometry_in() ? all_in_ + wall(options_.range_wait_s) : opened_ + wall(options_.odometry_wait_s);
}

void SwarmEstimatorNode::poll(WallClock::time_point now) {
  if (pending_ && now >= deadline()) {
    ++closed_by_wait_;
    close();
  }
}

void SwarmEstimatorNode::close() {
  if (!pending_) return;
  const std::int64_t t = *pending_;
  pending_.reset();
  for (std::size_t r = 0; r < pending_odometry_.size(); ++r)
    if (!pending_odometry_[r]) ++held_odometry_[r];
  if (last_) prediction_substeps_ += predict_swarm_interval(*estimator_, velocity_, t - *last_, config_.trial.dt);
  for (std::size_t n = 0; n < pending_ranges_.size(); ++n) {
    estimator_->update(pending_ranges_[n], pending_range_values_[n], height_);
    ++ranges_used_;
  }
  const bool ranged = !pending_ranges_.empty();
  pending_ranges_.clear();
  pending_range_values_.clear();
  // Range outages in message time, as the pair's runner reports them; a gap counts from
  // the first step.
  if (!last_range_) last_range_ = t;
  const double gap = seconds_of(t - *last_range_);
  if (ranged) {
    if (in_outage_ && options_.log) {
      options_.log(fmt::format("estimator: ranges back at t = {:.3f} s after {:.3f} s", seconds_of(t), gap));
    }
    in_outage_ = false;
    last_range_ = t;
  } else {
    ++estimates_without_range_;
    longest_range_gap_s_ = std::max(longest_range_gap_s_, gap);
    if (!in_outage_ && gap > options_.range_stale_s) {
      in_outage_ = true;
      ++range_outages_;
      if (options_.log) {
        options_.log(fmt::format("estimator: no range for {:.3f} s at t = {:.3f} s: predicting only",
                                 gap, seconds_of(t)));
      }
    }
  }
  last_ = t;
  live::publish_counted(bus_, counts_, swarm_estimate_record(t, *estimator_));
  ++estimates_;
  if (options_.duration && seconds_of(t) >= *options_.duration - 1e-9) finished_ = true;
}

void SwarmEstimatorNode::run(const StopFlag& stop) {
  while (!stop() && !finished_) {
    const auto now = WallClock::now();
    // Everything already queued first: a range in the queue must not miss its step.
    if (bus_.handle_one(std::min(deadline(), now + wall(0.1)))) bus_.handle_pending();
    poll(WallClock::now());
  }
}

nlohmann::ordered_json SwarmEstimatorNode::report() const {
  nlohmann::ordered_json j;
  j["node"] = "estimator";
  j["robots"] = robots_;
  j["estimator"] = estimator_->name();
  j["estimates"] = estimates_;
  j["last_utime"] = last_ ? *last_ : -1;
  j["ranges_used"] = ranges_used_;
  j["estimates_without_range"] = estimates_without_range_;
  j["range_outages"] = range_outages_;
  j["longest_range_gap_s"] = longest_range_gap_s_;
  j["prediction_substeps"] = prediction_substeps_;
  nlohmann::ordered_json held = nlohmann::ordered_json::object();
  for (int r = 0; r < robots_; ++r) held[std::to_string(r)] = held_odometry_[index(r)];
  j["held_odometry"] = held;
  j["closed_by_wait"] = closed_by_wait_;
  j["clock_resets"] = clock_resets_;
  nlohmann::ordered_json hyp = nlohmann::ordered_json::object();
  for (int k = 1; k < robots_; ++k) hyp[std::to_string(k)] = estimator_->hypotheses(k);
  j["hypotheses"] = hyp;
  const auto* joint = dynamic_cast<const JointSwarmEstimator*>(estimator_.get());
  j["reseeds"] = joint ? joint->reseeds() : 0;
  j["counts"] = counts_.to_json();
  return j;
}

// --- Controller --------------------------------------------------------------------------

SwarmControllerNode::SwarmControllerNode(LcmBus& bus, const LoadedConfig& config,
                                         const ControllerNodeOptions& options)
    : bus_(bus),
      config_(config),
      options_(options),
      robots_(swarm_size(config.config, "controller")),
      controller_(std::make_unique<SwarmControllerRunner>(options.controller, config.config, robots_,
                                                          options.seed)),
      failsafe_(options.estimate_timeout_s, options.failsafe_period_s) {
  subscriptions_.push_back(
      subscribe(bus_, channel::kSwarmEstimate, counts_, this, &SwarmControllerNode::on_estimate));
}

// The bus outlives the node: its handlers must not point at a destroyed node.
SwarmControllerNode::~SwarmControllerNode() { subscriptions_.clear(); }

void SwarmControllerNode::on_estimate(const SwarmEstimateRecord& m, const std::string& channel) {
  bool ours = static_cast<int>(m.followers.size()) == robots_ - 1;
  for (std::size_t f = 0; ours && f < m.followers.size(); ++f) ours = m.followers[f].robot == static_cast<int>(f) + 1;
  if (!ours) {
    ++counts_.invalid[channel];  // an estimate of another swarm, or its followers out of order
    return;
  }
  const std::optional<std::int64_t> newest =
      queued_ ? std::optional<std::int64_t>(queued_->utime) : last_utime_;
  const MessageTime when = live::classify_estimate_time(m.utime, newest);
  if (when == MessageTime::kStale) {
    ++counts_.stale[channel];
    return;
  }
  if (when == MessageTime::kRestarted) {
    ++clock_resets_;
    if (options_.log) {
      options_.log(fmt::format("controller: clock restarted ({:.3f} s -> {:.3f} s): new {}",
                               seconds_of(*newest), seconds_of(m.utime), options_.controller));
    }
    controller_ = std::make_unique<SwarmControllerRunner>(options_.controller, config_.config, robots_,
                                                          options_.seed);
    last_utime_.reset();
  }
  ++counts_.received[channel];
  if (queued_) ++superseded_;
  queued_ = m;
  failsafe_.estimate_arrived(WallClock::now());
}

void SwarmControllerNode::answer(const SwarmEstimateRecord& e) {
  const double dt = config_.config.trial.dt;
  // The step and time as the trial's (k * dt on the grid): the baseline's schedule is keyed on
  // the step (a skipped step's draw is made on the next), the NMPC's warm start moves by the
  // steps elapsed.
  const std::int64_t k = std::llround(static_cast<double>(e.utime) / (dt * 1e6));
  const double t = step_utime(k, dt) == e.utime ? static_cast<double>(k) * dt : seconds_of(e.utime);
  const std::vector<BodyVelocity>& u = controller_->command(e, k, t);
  // The command first: the simulator waits for it, CONTROLLER_STATUS is for the record.
  live::publish_counted(bus_, counts_, SwarmCommandRecord{e.utime, controller_->name(), u});
  if (controller_->reports_status()) {
    const ControllerStatus& s = controller_->status();
    live::publish_counted(bus_, counts_, StatusRecord{e.utime, controller_->name(), s});
    solve_ms_sum_ += s.solve_ms;
    solve_ms_max_ = std::max(solve_ms_max_, s.solve_ms);
    if (s.solve_ms > dt * 1e3) ++solves_over_dt_;
  }
  ++answered_;
  last_utime_ = e.utime;
  if (failsafe_.answered() && options_.log) {
    options_.log(fmt::format("controller: estimates back at t = {:.3f} s", seconds_of(e.utime)));
  }
}

void SwarmControllerNode::publish_zero() {
  const std::int64_t u = last_utime_.value_or(0);
  live::publish_counted(bus_, counts_,
                        SwarmCommandRecord{u, controller_->name(),
                                           std::vector<BodyVelocity>(index(robots_), BodyVelocity::Zero())});
  ControllerStatus s;
  s.termination = "FAILSAFE_NO_ESTIMATE";
  s.fallback = true;
  s.solver_failures = controller_->status().solver_failures;
  live::publish_counted(bus_, counts_, StatusRecord{u, controller_->name(), s});
  ++failsafe_commands_;
}

void SwarmControllerNode::poll(WallClock::time_point now) {
  if (queued_) {
    const SwarmEstimateRecord e = std::move(*queued_);
    queued_.reset();
    if (options_.duration && seconds_of(e.utime) >= *options_.duration - 1e-9) {
      finished_ = true;  // the end of the run: the estimate at the final time is not answered
      return;
    }
    answer(e);
    return;
  }
  const auto due = failsafe_.poll(now);
  if (due == FailsafeTimer::Due::kFirst && options_.log) {
    options_.log(fmt::format(
        "controller: no estimate for {:.3f} s (last t = {:.3f} s): commanding zero velocity",
        options_.estimate_timeout_s, seconds_of(last_utime_.value_or(0))));
  }
  if (due != FailsafeTimer::Due::kNothing) publish_zero();
}

void SwarmControllerNode::run(const StopFlag& stop) {
  while (!stop() && !finished_) {
    const auto deadline = failsafe_.deadline(WallClock::now() + wall(0.05));
    if (bus_.handle_one(deadline)) bus_.handle_pending();  // answer only the newest estimate
    poll(WallClock::now());
  }
}

nlohmann::ordered_json SwarmControllerNode::report() const {
  nlohmann::ordered_json j;
  j["node"] = "controller";
  j["controller"] = controller_->name();
  j["robots"] = robots_;
  j["answered"] = answered_;
  j["superseded"] = superseded_;
  j["failsafe_episodes"] = failsafe_.episodes();
  j["failsafe_commands"] = failsafe_commands_;
  j["clock_resets"] = clock_resets_;
  if (controller_->reports_status()) {
    j["solver_failures"] = controller_->status().solver_failures;
    j["solve_ms_mean"] = answered_ > 0 ? solve_ms_sum_ / static_cast<double>(answered_) : 0.0;
    j["solve_ms_max"] = solve_ms_max_;
    j["solves_over_dt"] = solves_over_dt_;
  }
  j["counts"] = counts_.to_json();
  return j;
}

}  // namespace obsloc
