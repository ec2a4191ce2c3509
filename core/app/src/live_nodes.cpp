// The live nodes: simulator, estimator and controller over LCM.
#include "obsloc/app/live_nodes.hpp"

#include "live_node_parts.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "obsloc/app/controller_factory.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/io/channels.hpp"

namespace obsloc {

using live::MessageTime;
using live::seconds_of;
using live::subscribe;
using live::wall;

// --- Simulator ---------------------------------------------------------------------------

SimNode::SimNode(LcmBus& bus, const LoadedConfig& config, const SimNodeOptions& options)
    : bus_(bus), config_(config), options_(options) {
  const Config& cfg = config_.config;
  sim_ = std::make_unique<Simulator>(trial_simulator(cfg.sim, options.seed, options.relative_yaw));
  if (options.duration) total_steps_ = std::llround(*options.duration / cfg.trial.dt);
  if (!(options.speed > 0.0)) throw std::invalid_argument("sim node: speed must be > 0");
  subscriptions_.push_back(
      subscribe(bus_, channel::kVelocityCommand, counts_, this, &SimNode::on_command));
}

// The bus outlives the node: its handlers must not point at a destroyed node.
SimNode::~SimNode() { subscriptions_.clear(); }

template <class Record>
void SimNode::publish(const Record& r) {
  live::publish_counted(bus_, counts_, r);
}

std::int64_t SimNode::steps_done() const { return sim_->step_index(); }
std::int64_t SimNode::utime() const { return step_utime(sim_->step_index(), config_.config.trial.dt); }
bool SimNode::finished() const { return total_steps_ >= 0 && steps_done() >= total_steps_; }

void SimNode::on_command(const CommandRecord& m, const std::string& channel) {
  if (held_utime_ >= 0 && m.utime < held_utime_ && held_utime_ - m.utime <= kClockResetUs) {
    ++counts_.stale[channel];  // overtaken by a newer command
    return;
  }
  held_ = m.u;
  held_utime_ = m.utime;
  ++counts_.received[channel];
}

void SimNode::start() {
  if (started_) return;
  started_ = true;
  publish(run_meta(options_.meta_controller, options_.seed, -1, config_));
  const std::int64_t u = utime();
  publish(OdometryRecord{u, 0, 0.0, 0.0, 0.0, sim_->pose_i().height});
  publish(OdometryRecord{u, 1, 0.0, 0.0, 0.0, sim_->pose_j().height});
  publish(truth_record(u, *sim_));
}

void SimNode::step() {
  if (!started_) start();
  if (!command_current()) ++steps_with_old_command_;
  const Measurements m = sim_->step(held_);
  const std::int64_t u = utime();
  publish(odometry_record(u, 0, m));
  publish(odometry_record(u, 1, m));
  if (m.has_range) publish(RangeRecord{u, 0, 1, m.range});
  publish(truth_record(u, *sim_));
}

void SimNode::run(const StopFlag& stop) {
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

nlohmann::ordered_json SimNode::report() const {
  nlohmann::ordered_json j;
  j["node"] = "sim";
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
  j["counts"] = counts_.to_json();
  return j;
}

// --- Estimator ---------------------------------------------------------------------------

EstimatorNode::EstimatorNode(LcmBus& bus, const Config& config,
                             const EstimatorNodeOptions& options)
    : bus_(bus), config_(config), options_(options) {
  if (config.estimator.fusion_lag > 0.0 && options_.log) {
    options_.log(fmt::format("estimator: estimator.fusion_lag = {} s is not applied live: messages "
                             "carry their arrival times, so they are fused on arrival",
                             config.estimator.fusion_lag));
  }
  reset();
  for (const char* ch : {channel::kOdometryI, channel::kOdometryJ}) {
    subscriptions_.push_back(subscribe(bus_, ch, counts_, this, &EstimatorNode::on_odometry));
  }
  subscriptions_.push_back(subscribe(bus_, channel::kRange, counts_, this, &EstimatorNode::on_range));
}

// The bus outlives the node: its handlers must not point at a destroyed node.
EstimatorNode::~EstimatorNode() { subscriptions_.clear(); }

void EstimatorNode::reset() {
  runner_ = std::make_unique<EstimatorRunner>(config_.estimator, config_.ekf, config_.trial.dt,
                                              options_.range_stale_s);
  for (auto& robot : held_)
    for (double& v : robot) v = 0.0;
  pending_.reset();
  pending_range_.reset();
  pending_odometry_[0] = pending_odometry_[1] = false;
}

bool EstimatorNode::admit(std::int64_t t, const std::string& channel) {
  const std::optional<std::int64_t> last =
      runner_->started() ? std::optional<std::int64_t>(runner_->utime()) : std::nullopt;
  const live::Admission a = live::admit_estimator_message(t, channel, pending_, last,
                                                          clock_guard_, counts_, options_.log);
  if (a == live::Admission::kNewClock) {
    ++clock_resets_;
    reset();
  }
  return a != live::Admission::kDrop;
}

void EstimatorNode::open(std::int64_t t) {
  pending_ = t;
  pending_odometry_[0] = pending_odometry_[1] = false;
  pending_range_.reset();
  opened_ = WallClock::now();
}

void EstimatorNode::on_odometry(const OdometryRecord& m, const std::string& channel) {
  const int robot = channel == channel::kOdometryI ? 0 : 1;
  if (m.robot != robot) {
    ++counts_.invalid[channel];  // robot field does not match the channel
    return;
  }
  if (!admit(m.utime, channel)) return;
  if (pending_ && m.utime > *pending_) close();
  if (!pending_) open(m.utime);
  if (pending_odometry_[robot]) {
    ++counts_.stale[channel];  // a second message for the same time: keep the first
    return;
  }
  held_[robot][0] = m.vx;
  held_[robot][1] = m.vy;
  held_[robot][2] = m.yaw_rate;
  held_[robot][3] = m.height;
  pending_odometry_[robot] = true;
  if (pending_odometry_[0] && pending_odometry_[1]) both_in_ = WallClock::now();
  ++counts_.received[channel];
  try_close();
}

void EstimatorNode::on_range(const RangeRecord& m, const std::string& channel) {
  if (!((m.from_robot == 0 && m.to_robot == 1) || (m.from_robot == 1 && m.to_robot == 0))) {
    ++counts_.invalid[channel];  // the pair's node: a swarm's range is not for it
    return;
  }
  if (!admit(m.utime, channel)) return;
  if (pending_ && m.utime > *pending_) close();
  if (!pending_) open(m.utime);
  if (pending_range_) {
    ++counts_.stale[channel];
    return;
  }
  pending_range_ = m.range;
  ++counts_.received[channel];
  try_close();
}

void EstimatorNode::try_close() {
  if (pending_ && pending_odometry_[0] && pending_odometry_[1] && pending_range_) close();
}

WallClock::time_point EstimatorNode::deadline() const {
  if (!pending_) return WallClock::time_point::max();
  const bool both = pending_odometry_[0] && pending_odometry_[1];
  return both ? both_in_ + wall(options_.range_wait_s) : opened_ + wall(options_.odometry_wait_s);
}

void EstimatorNode::poll(WallClock::time_point now) {
  if (pending_ && now >= deadline()) {
    ++closed_by_wait_;
    close();
  }
}

void EstimatorNode::close() {
  if (!pending_) return;
  const std::int64_t t = *pending_;
  for (int r = 0; r < 2; ++r)
    if (!pending_odometry_[r]) ++held_odometry_[r];
  Input u;
  u << held_[0][0], held_[0][1], held_[0][2], held_[1][0], held_[1][1], held_[1][2];
  const double dh = held_[1][3] - held_[0][3];
  const std::optional<double> range = pending_range_;
  pending_.reset();
  pending_range_.reset();
  runner_->advance(t, u, dh, range);
  bus_.publish(estimate_record(*runner_));
  ++counts_.published[channel::kRelativeEstimate];
  ++estimates_;
  if (options_.log) {
    if (runner_->outage_started()) {
      options_.log(fmt::format("estimator: no range for {:.3f} s at t = {:.3f} s: predicting only",
                               runner_->range_gap_s(), seconds_of(t)));
    }
    if (runner_->outage_ended()) {
      options_.log(fmt::format("estimator: ranges back at t = {:.3f} s after {:.3f} s",
                               seconds_of(t), runner_->stats().longest_range_gap_s));
    }
  }
  if (options_.duration && seconds_of(t) >= *options_.duration - 1e-9) finished_ = true;
}

void EstimatorNode::run(const StopFlag& stop) {
  while (!stop() && !finished_) {
    const auto now = WallClock::now();
    // Everything already queued first: a range that is in the queue must not miss its step
    // because this process was scheduled out past the wait.
    if (bus_.handle_one(std::min(deadline(), now + wall(0.1)))) bus_.handle_pending();
    poll(WallClock::now());
  }
}

nlohmann::ordered_json EstimatorNode::report() const {
  nlohmann::ordered_json j;
  j["node"] = "estimator";
  j["estimates"] = estimates_;
  j["last_utime"] = runner_->started() ? runner_->utime() : -1;
  const auto& s = runner_->stats();
  j["ranges_used"] = s.ranges_used;
  j["estimates_without_range"] = s.estimates_without_range;
  j["range_outages"] = s.range_outages;
  j["longest_range_gap_s"] = s.longest_range_gap_s;
  j["split_intervals"] = s.split_intervals;
  j["held_odometry"] = {{"i", held_odometry_[0]}, {"j", held_odometry_[1]}};
  j["closed_by_wait"] = closed_by_wait_;
  j["clock_resets"] = clock_resets_;
  j["hypotheses"] = runner_->hypotheses();
  j["counts"] = counts_.to_json();
  return j;
}

// --- Controller --------------------------------------------------------------------------

ControllerNode::ControllerNode(LcmBus& bus, const LoadedConfig& config,
                               const ControllerNodeOptions& options)
    : bus_(bus),
      config_(config),
      options_(options),
      controller_(make_controller(options.controller, config.config, options.seed)),
      config_task_(config.config.task),
      failsafe_(options.estimate_timeout_s, options.failsafe_period_s) {
  subscriptions_.push_back(
      subscribe(bus_, channel::kRelativeEstimate, counts_, this, &ControllerNode::on_estimate));
  // With a task of its own the node publishes FORMATION_REFERENCE itself (and would hear
  // its own messages); without one, an external task layer may send references.
  if (!config_task_.active()) {
    subscriptions_.push_back(
        subscribe(bus_, channel::kFormationReference, counts_, this, &ControllerNode::on_reference));
  }
}

// The bus outlives the node: its handlers must not point at a destroyed node.
ControllerNode::~ControllerNode() { subscriptions_.clear(); }

template <class Record>
void ControllerNode::publish(const Record& r) {
  live::publish_counted(bus_, counts_, r);
}

void ControllerNode::on_estimate(const EstimateRecord& m, const std::string& channel) {
  const std::optional<std::int64_t> newest =
      queued_ ? std::optional<std::int64_t>(queued_->utime) : last_utime_;
  const MessageTime when = live::classify_estimate_time(m.utime, newest);
  if (when != MessageTime::kInOrder) {
    if (when == MessageTime::kRestarted) {
      ++clock_resets_;
      if (options_.log) {
        options_.log(fmt::format("controller: clock restarted ({:.3f} s -> {:.3f} s): new {}",
                                 seconds_of(*newest), seconds_of(m.utime), options_.controller));
      }
      controller_ = make_controller(options_.controller, config_.config, options_.seed);
      status_ = ControllerStatus{};
      last_utime_.reset();
      last_step_ = -1;
    } else {
      ++counts_.stale[channel];
      return;
    }
  }
  ++counts_.received[channel];
  if (queued_) ++superseded_;
  queued_ = m;
  failsafe_.estimate_arrived(WallClock::now());
}

void ControllerNode::on_reference(const ReferenceRecord& m, const std::string& channel) {
  ++counts_.received[channel];
  if (m.weight <= 0.0) {
    external_task_.reset();
    return;
  }
  TaskParams p = config_.config.task;
  p.scenario = "formation";
  p.formation = m.p;
  p.w_C = m.weight;
  p.circle_start = std::numeric_limits<double>::infinity();  // hold this reference
  external_task_.emplace(p);
}

void ControllerNode::answer(const EstimateRecord& e, WallClock::time_point now) {
  const double dt = config_.config.trial.dt;
  const std::int64_t k = std::llround(static_cast<double>(e.utime) / (dt * 1e6));
  const bool on_grid = step_utime(k, dt) == e.utime;
  const double t = on_grid ? static_cast<double>(k) * dt : seconds_of(e.utime);
  const Task* task = config_task_.active() ? &config_task_
                     : external_task_      ? &*external_task_
                                           : nullptr;
  ControllerInput in;
  in.estimate = e.x;
  in.covariance = e.P;
  in.task = task;
  // The random baseline keys its schedule on the step index: give it the steps it missed
  // (cheap), so that a dropped estimate does not skip a velocity change.
  if (controller_->name() == "random" && last_step_ >= 0 && k > last_step_ + 1) {
    ControllerStatus ignored;
    for (std::int64_t s = std::max(last_step_ + 1, k - 1'000'000); s < k; ++s) {
      in.step = s;
      in.t = static_cast<double>(s) * dt;
      controller_->command(in, ignored);
      ++caught_up_steps_;
    }
  }
  in.step = k;
  in.t = t;
  const Input u = controller_->command(in, status_);
  publish(CommandRecord{e.utime, u});
  publish(StatusRecord{e.utime, controller_->name(), status_});
  if (config_task_.active()) publish(reference_record(e.utime, config_task_, t));
  solve_ms_max_ = std::max(solve_ms_max_, status_.solve_ms);
  ++answered_;
  last_utime_ = e.utime;
  last_step_ = k;
  if (failsafe_.answered()) {
    if (options_.log) {
      options_.log(fmt::format("controller: estimates back at t = {:.3f} s", seconds_of(e.utime)));
    }
  }
  (void)now;
}

void ControllerNode::publish_zero() {
  const std::int64_t u = last_utime_.value_or(0);
  publish(CommandRecord{u, Input::Zero()});
  ControllerStatus s;
  s.termination = "FAILSAFE_NO_ESTIMATE";
  s.fallback = true;
  s.solver_failures = status_.solver_failures;
  publish(StatusRecord{u, controller_->name(), s});
  ++failsafe_commands_;
}

void ControllerNode::poll(WallClock::time_point now) {
  if (queued_) {
    const EstimateRecord e = *queued_;
    queued_.reset();
    if (options_.duration && seconds_of(e.utime) >= *options_.duration - 1e-9) {
      finished_ = true;  // the end of the run: the estimate at the final time is not answered
      return;
    }
    answer(e, now);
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

void ControllerNode::run(const StopFlag& stop) {
  while (!stop() && !finished_) {
    const auto deadline = failsafe_.deadline(WallClock::now() + wall(0.05));
    if (bus_.handle_one(deadline)) bus_.handle_pending();  // answer only the newest estimate
    poll(WallClock::now());
  }
}

nlohmann::ordered_json ControllerNode::report() const {
  nlohmann::ordered_json j;
  j["node"] = "controller";
  j["controller"] = controller_->name();
  j["answered"] = answered_;
  j["superseded"] = superseded_;
  j["caught_up_steps"] = caught_up_steps_;
  j["failsafe_episodes"] = failsafe_.episodes();
  j["failsafe_commands"] = failsafe_commands_;
  j["clock_resets"] = clock_resets_;
  j["solver_failures"] = status_.solver_failures;
  j["solve_ms_max"] = solve_ms_max_;
  j["counts"] = counts_.to_json();
  return j;
}

}  // namespace obsloc
