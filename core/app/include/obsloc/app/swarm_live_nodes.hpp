// The live system for a swarm (sim.robots M > 2, docs/live.md#a-swarm): the swarm simulator,
// the swarm estimator and the swarm's controller (the random baseline or the swarm NMPC) as
// separate nodes on an io LcmBus, the pair's nodes (live_nodes.hpp) for M robots. They take
// the pair nodes' options, clock
// and rules: the simulator owns the clock and flies the latest SWARM_COMMAND it holds; the
// estimator closes a step when every robot's odometry and a range for its time are in, a
// later message arrives or its wait runs out, holding a robot's last odometry when its own
// did not come (counted); the controller answers the newest estimate and commands zero
// velocity after an estimate timeout. With `lockstep` a live swarm run reproduces the
// in-process swarm trial (swarm_trial.hpp) estimate for estimate and command for command.
//
// Bad input never stops a node: what does not decode or is non-finite is dropped and counted
// by the bus; a message for a robot or pair outside this swarm (odometry whose robot does not
// match its channel, a range with a robot >= M, an estimate or command for another swarm size,
// an estimate whose followers are not 1..M-1 in order) is counted as invalid by the node; an
// older one as stale.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/app/clock_jump_guard.hpp"
#include "obsloc/app/failsafe_timer.hpp"
#include "obsloc/app/live_nodes.hpp"
#include "obsloc/app/swarm_controller_runner.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/io/lcm_bus.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/io/swarm_records.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace obsloc {

// --- Simulator ---------------------------------------------------------------------------

// Subscribes SWARM_COMMAND; publishes TRIAL_META once, then every robot's odometry
// (ODOMETRY_I, ODOMETRY_J, ODOMETRY_J2, ...), the step's range of the shared schedule (RANGE,
// with both robot ids) and SWARM_GROUND_TRUTH every step. At start it announces t = 0 with
// SWARM_GROUND_TRUTH and zero-velocity odometry of every robot. Until a command arrives the
// robots hover; afterwards the latest is held. Throws std::invalid_argument for what the swarm
// cannot do (M < 3, sensor faults, relative_yaw).
class SwarmSimNode {
 public:
  SwarmSimNode(LcmBus& bus, const LoadedConfig& config, const SimNodeOptions& options);
  ~SwarmSimNode();
  SwarmSimNode(const SwarmSimNode&) = delete;
  SwarmSimNode& operator=(const SwarmSimNode&) = delete;

  void start();
  void step();
  void run(const StopFlag& stop);  // start(), then paced steps until finished or stopped

  bool finished() const;
  std::int64_t steps_done() const { return sim_->step_index(); }
  std::int64_t utime() const;
  bool command_current() const { return held_utime_ == utime(); }
  const std::vector<BodyVelocity>& held_command() const { return held_; }
  const SwarmSimulator& simulator() const { return *sim_; }
  const ChannelCounts& counts() const { return counts_; }
  nlohmann::ordered_json report() const;

 private:
  void on_command(const SwarmCommandRecord& m, const std::string& channel);

  LcmBus& bus_;
  std::vector<LcmBus::Subscription> subscriptions_;
  LoadedConfig config_;
  SimNodeOptions options_;
  int robots_;
  std::unique_ptr<SwarmSimulator> sim_;
  std::int64_t total_steps_ = -1;  // -1: unlimited
  std::vector<BodyVelocity> held_;
  std::int64_t held_utime_ = -1;
  bool started_ = false;
  ChannelCounts counts_;
  long ranges_ = 0;
  long steps_with_old_command_ = 0;
  long lockstep_timeouts_ = 0;
  long resyncs_ = 0;
  double wall_s_ = 0.0;
};

// --- Estimator ---------------------------------------------------------------------------

// Subscribes every robot's odometry and RANGE; publishes SWARM_ESTIMATE once per step time,
// from the configured swarm estimator (estimator.swarm: joint or star). Each step predicts
// from the previous estimate's time with every robot's velocities (one trial.dt step, else
// sub-steps of at most dt) and then fuses the step's ranges in arrival order.
class SwarmEstimatorNode {
 public:
  SwarmEstimatorNode(LcmBus& bus, const Config& config, const EstimatorNodeOptions& options);
  ~SwarmEstimatorNode();
  SwarmEstimatorNode(const SwarmEstimatorNode&) = delete;
  SwarmEstimatorNode& operator=(const SwarmEstimatorNode&) = delete;

  // Closes the open step if its wait has run out at `now`.
  void poll(WallClock::time_point now);
  void run(const StopFlag& stop);
  bool finished() const { return finished_; }
  const SwarmEstimator& estimator() const { return *estimator_; }
  const ChannelCounts& counts() const { return counts_; }
  nlohmann::ordered_json report() const;

 private:
  void on_odometry(const OdometryRecord& m, const std::string& channel);
  void on_range(const RangeRecord& m, const std::string& channel);
  bool admit(std::int64_t t, const std::string& channel);
  void open(std::int64_t t);
  void close();
  void try_close();
  void reset();
  bool all_odometry_in() const;
  WallClock::time_point deadline() const;

  LcmBus& bus_;
  std::vector<LcmBus::Subscription> subscriptions_;
  Config config_;
  EstimatorNodeOptions options_;
  int robots_;
  std::unique_ptr<SwarmEstimator> estimator_;
  std::optional<std::int64_t> last_;  // the last closed step's time
  std::vector<BodyVelocity> velocity_;  // held per robot
  std::vector<double> height_;
  std::optional<std::int64_t> pending_;
  std::vector<bool> pending_odometry_;
  std::vector<RobotPair> pending_ranges_;
  std::vector<double> pending_range_values_;
  WallClock::time_point opened_;
  WallClock::time_point all_in_;
  std::optional<std::int64_t> last_range_;  // message time of the last fused range
  bool in_outage_ = false;
  bool finished_ = false;
  ChannelCounts counts_;
  std::vector<long> held_odometry_;
  long ranges_used_ = 0;
  long estimates_without_range_ = 0;
  long range_outages_ = 0;
  double longest_range_gap_s_ = 0.0;
  long prediction_substeps_ = 0;
  long closed_by_wait_ = 0;
  long clock_resets_ = 0;
  ClockJumpGuard clock_guard_;  // a clock jump only when the next messages confirm it
  long estimates_ = 0;
};

// --- Controller --------------------------------------------------------------------------

// Subscribes SWARM_ESTIMATE; publishes SWARM_COMMAND for the newest estimate (older ones still
// queued are superseded, counted), from the swarm controller as the in-process swarm trial runs
// it (SwarmControllerRunner: options.controller "random" or "nmpc", the configured task): the
// random baseline of every robot at the estimate's step (its schedule catches up over steps it
// did not see by itself), or the swarm NMPC at robot 0 on the estimate, which also publishes
// CONTROLLER_STATUS (solve time, iterations, cost, f_O, violations) with every command. After
// estimate_timeout_s without an estimate it commands zero velocity to every robot
// (SWARM_COMMAND, and CONTROLLER_STATUS with termination "FAILSAFE_NO_ESTIMATE") every
// failsafe_period_s until estimates return. Another controller name: std::invalid_argument.
class SwarmControllerNode {
 public:
  SwarmControllerNode(LcmBus& bus, const LoadedConfig& config, const ControllerNodeOptions& options);
  ~SwarmControllerNode();
  SwarmControllerNode(const SwarmControllerNode&) = delete;
  SwarmControllerNode& operator=(const SwarmControllerNode&) = delete;

  void poll(WallClock::time_point now);
  void run(const StopFlag& stop);
  bool finished() const { return finished_; }
  bool failsafe_active() const { return failsafe_.active(); }
  const ChannelCounts& counts() const { return counts_; }
  nlohmann::ordered_json report() const;

 private:
  void on_estimate(const SwarmEstimateRecord& m, const std::string& channel);
  void answer(const SwarmEstimateRecord& e);
  void publish_zero();

  LcmBus& bus_;
  std::vector<LcmBus::Subscription> subscriptions_;
  LoadedConfig config_;
  ControllerNodeOptions options_;
  int robots_;
  std::unique_ptr<SwarmControllerRunner> controller_;
  std::optional<SwarmEstimateRecord> queued_;
  std::optional<std::int64_t> last_utime_;
  FailsafeTimer failsafe_;
  bool finished_ = false;
  ChannelCounts counts_;
  long answered_ = 0;
  long superseded_ = 0;
  long failsafe_commands_ = 0;
  long clock_resets_ = 0;
  // The NMPC's solves: their total and longest time, and how many took longer than trial.dt
  // (at --speed 1 such a solve cannot answer before the next step).
  double solve_ms_sum_ = 0.0;
  double solve_ms_max_ = 0.0;
  long solves_over_dt_ = 0;
};

}  // namespace obsloc
