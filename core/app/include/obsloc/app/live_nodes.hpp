// The live system: simulator, estimator and controller as separate nodes that talk only
// through LCM messages (docs/live.md). Each node owns nothing but its subscriptions on an
// io LcmBus and its own state, so the same classes run as separate processes on a UDP multicast bus
// (`obsloc node ...`) or together on one in-process `memq://` bus (tests).
//
// Clock: the simulator steps on its own clock (trial.dt of simulated time per tick, paced at
// `speed` times real time) and flies the latest command it holds; every message carries the
// simulated time (utime) of the step it belongs to. The estimator advances to each step's
// time when both robots' odometry (and the range, if one comes) for that time are in. The
// controller answers the newest estimate with a command stamped with the estimate's time.
// With `lockstep` the simulator waits (up to a timeout) for the command that answers the
// current step before stepping, which makes a live run reproduce the in-process trial.
//
// Bad input never stops a node: a message that does not decode, or decodes to non-finite
// or out-of-range values, is dropped and counted by the bus; so is one older than what the node already
// has (stale). A message more than 1 s of message time older than the newest one means the
// publisher's clock restarted (a new simulation): the node then starts afresh and counts it.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/app/clock_jump_guard.hpp"
#include "obsloc/app/failsafe_timer.hpp"
#include "obsloc/control/controller.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/lcm_bus.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {
using StopFlag = std::function<bool()>;
using LogLine = std::function<void(const std::string&)>;

// A message this much older (message time) than the newest means a restarted clock.
inline constexpr std::int64_t kClockResetUs = 1'000'000;

// --- Simulator ---------------------------------------------------------------------------

struct SimNodeOptions {
  std::uint64_t seed = 1;
  std::optional<double> duration;     // s of simulated time; none: until stopped
  double speed = 1.0;                 // simulated seconds per wall second
  bool lockstep = false;              // wait for the command of the current step
  double lockstep_timeout_s = 1.0;    // wall s to wait for it before flying the held one
  std::string meta_controller;        // TRIAL_META.controller (what `obsloc live` runs)
  std::optional<double> relative_yaw; // paper example: yaw_i = 0, yaw_j = this
};

// Subscribes VELOCITY_COMMAND; publishes TRIAL_META once, then ODOMETRY_I, ODOMETRY_J,
// RANGE (every sim.range_period_steps) and GROUND_TRUTH every step. At start it announces
// t = 0 with GROUND_TRUTH and a zero-velocity odometry pair (the robots at rest), which
// starts the estimator's clock so that the first command answers the t = 0 estimate.
// Until a command arrives the robots hover (zero velocity); afterwards the latest command
// is held.
class SimNode {
 public:
  SimNode(LcmBus& bus, const LoadedConfig& config, const SimNodeOptions& options);
  ~SimNode();
  SimNode(const SimNode&) = delete;
  SimNode& operator=(const SimNode&) = delete;

  void start();
  void step();
  void run(const StopFlag& stop);  // start(), then paced steps until finished or stopped

  bool finished() const;
  std::int64_t steps_done() const;
  std::int64_t utime() const;  // simulated time now
  // The held command answers the current step (its utime is the current time).
  bool command_current() const { return held_utime_ == utime(); }
  const Input& held_command() const { return held_; }
  const Simulator& simulator() const { return *sim_; }
  const ChannelCounts& counts() const { return counts_; }
  nlohmann::ordered_json report() const;

 private:
  void on_command(const CommandRecord& m, const std::string& channel);
  template <class Record>
  void publish(const Record& r);

  LcmBus& bus_;
  std::vector<LcmBus::Subscription> subscriptions_;
  LoadedConfig config_;
  SimNodeOptions options_;
  std::unique_ptr<Simulator> sim_;
  std::int64_t total_steps_ = -1;  // -1: unlimited
  Input held_ = Input::Zero();
  std::int64_t held_utime_ = -1;
  bool started_ = false;
  ChannelCounts counts_;
  long steps_with_old_command_ = 0;
  long lockstep_timeouts_ = 0;
  long resyncs_ = 0;
  double wall_s_ = 0.0;
};

// --- Estimator ---------------------------------------------------------------------------

struct EstimatorNodeOptions {
  double range_wait_s = 0.002;    // wall s to wait for a step's range after both odometries
  double odometry_wait_s = 0.02;  // wall s to wait for the other robot's odometry
  double range_stale_s = 0.5;     // message-time s without a range reported as an outage
  std::optional<double> duration; // finish after the estimate at or after this time (s)
  LogLine log;                    // status lines (outages, restarts); none: silent
};

// Subscribes ODOMETRY_I, ODOMETRY_J, RANGE; publishes RELATIVE_ESTIMATE once per step time.
// A step closes when both odometries and a range for its time are in, when a message for a
// later time arrives, or when the waits above run out. A robot whose odometry did not come
// holds its last one (counted); a step without a range only predicts (range_used = false in
// the estimate, counted, and an outage line after range_stale_s).
class EstimatorNode {
 public:
  EstimatorNode(LcmBus& bus, const Config& config, const EstimatorNodeOptions& options);
  ~EstimatorNode();
  EstimatorNode(const EstimatorNode&) = delete;
  EstimatorNode& operator=(const EstimatorNode&) = delete;

  // Closes the open step if its wait has run out at `now`.
  void poll(WallClock::time_point now);
  void run(const StopFlag& stop);
  bool finished() const { return finished_; }
  const EstimatorRunner& runner() const { return *runner_; }
  const ChannelCounts& counts() const { return counts_; }
  nlohmann::ordered_json report() const;

 private:
  void on_odometry(const OdometryRecord& m, const std::string& channel);
  void on_range(const RangeRecord& m, const std::string& channel);
  // Handles a message for time t: false if it is stale (counted) and must be dropped.
  bool admit(std::int64_t t, const std::string& channel);
  void open(std::int64_t t);
  void close();
  void try_close();
  void reset();
  WallClock::time_point deadline() const;

  LcmBus& bus_;
  std::vector<LcmBus::Subscription> subscriptions_;
  Config config_;
  EstimatorNodeOptions options_;
  std::unique_ptr<EstimatorRunner> runner_;
  double held_[2][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}};  // vx, vy, yaw rate, height per robot
  std::optional<std::int64_t> pending_;
  bool pending_odometry_[2] = {false, false};
  std::optional<double> pending_range_;
  WallClock::time_point opened_;   // the step's first message
  WallClock::time_point both_in_;  // both odometries in
  bool finished_ = false;
  ChannelCounts counts_;
  long held_odometry_[2] = {0, 0};
  long closed_by_wait_ = 0;
  long clock_resets_ = 0;
  ClockJumpGuard clock_guard_;  // a clock jump only when the next messages confirm it
  long estimates_ = 0;
};

// --- Controller --------------------------------------------------------------------------

struct ControllerNodeOptions {
  std::string controller = "random";  // "random" or "nmpc"
  std::uint64_t seed = 1;
  double estimate_timeout_s = 0.5;    // wall s without an estimate before commanding zero
  double failsafe_period_s = 0.1;     // wall s between zero commands while it lasts
  std::optional<double> duration;     // finish at the first estimate at or after this time (s)
  LogLine log;
};

// Subscribes RELATIVE_ESTIMATE (and FORMATION_REFERENCE when the configured scenario has no
// task of its own); publishes VELOCITY_COMMAND and CONTROLLER_STATUS for the newest estimate
// (older ones still queued are superseded, counted), plus FORMATION_REFERENCE when the
// configured scenario is "formation" (the node is then the task layer, as in the trial).
// Between estimates the simulator holds the last command; after estimate_timeout_s without
// one the node commands zero velocity (termination "FAILSAFE_NO_ESTIMATE") until estimates
// return.
class ControllerNode {
 public:
  ControllerNode(LcmBus& bus, const LoadedConfig& config, const ControllerNodeOptions& options);
  ~ControllerNode();
  ControllerNode(const ControllerNode&) = delete;
  ControllerNode& operator=(const ControllerNode&) = delete;

  // Answers the newest queued estimate, if any; runs the failsafe at `now`.
  void poll(WallClock::time_point now);
  void run(const StopFlag& stop);
  bool finished() const { return finished_; }
  bool failsafe_active() const { return failsafe_.active(); }
  const ChannelCounts& counts() const { return counts_; }
  nlohmann::ordered_json report() const;

 private:
  void on_estimate(const EstimateRecord& m, const std::string& channel);
  void on_reference(const ReferenceRecord& m, const std::string& channel);
  void answer(const EstimateRecord& e, WallClock::time_point now);
  void publish_zero();
  template <class Record>
  void publish(const Record& r);

  LcmBus& bus_;
  std::vector<LcmBus::Subscription> subscriptions_;
  LoadedConfig config_;
  ControllerNodeOptions options_;
  std::unique_ptr<Controller> controller_;
  Task config_task_;
  std::optional<Task> external_task_;
  std::optional<EstimateRecord> queued_;
  std::optional<std::int64_t> last_utime_;
  std::int64_t last_step_ = -1;
  FailsafeTimer failsafe_;
  bool finished_ = false;
  ControllerStatus status_;
  ChannelCounts counts_;
  long answered_ = 0;
  long superseded_ = 0;
  long caught_up_steps_ = 0;
  long failsafe_commands_ = 0;
  long clock_resets_ = 0;
  double solve_ms_max_ = 0.0;
};

}  // namespace obsloc
