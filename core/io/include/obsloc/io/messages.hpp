// Building, checking and decoding obsloc's LCM messages: shared by the in-process trial,
// the live nodes (separate processes on an LCM bus) and replay, so that every producer
// fills a message the same way and every consumer rejects the same bad input.
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "obsloc/control/controller.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/model/types.hpp"

#include "obsloc/controller_status_t.hpp"
#include "obsloc/formation_reference_t.hpp"
#include "obsloc/ground_truth_t.hpp"
#include "obsloc/odometry_t.hpp"
#include "obsloc/range_t.hpp"
#include "obsloc/relative_estimate_t.hpp"
#include "obsloc/trial_meta_t.hpp"
#include "obsloc/velocity_command_t.hpp"

namespace obsloc {

// Channel names (lcmtypes/README.md).
namespace channel {
inline constexpr const char* kTrialMeta = "TRIAL_META";
inline constexpr const char* kOdometryI = "ODOMETRY_I";
inline constexpr const char* kOdometryJ = "ODOMETRY_J";
inline constexpr const char* kRange = "RANGE";
inline constexpr const char* kGroundTruth = "GROUND_TRUTH";
inline constexpr const char* kRelativeEstimate = "RELATIVE_ESTIMATE";
inline constexpr const char* kVelocityCommand = "VELOCITY_COMMAND";
inline constexpr const char* kControllerStatus = "CONTROLLER_STATUS";
inline constexpr const char* kFormationReference = "FORMATION_REFERENCE";
// Replay's what-if controller (docs/live.md): what it would have commanded at each estimate.
inline constexpr const char* kWhatIfVelocityCommand = "WHATIF_VELOCITY_COMMAND";
inline constexpr const char* kWhatIfControllerStatus = "WHATIF_CONTROLLER_STATUS";
}  // namespace channel

// Microseconds of step `step` on a grid of `dt` seconds: llround(step * dt * 1e6).
std::int64_t step_utime(std::int64_t step, double dt);

// --- Building ------------------------------------------------------------------------------
ground_truth_t truth_message(std::int64_t utime, const Simulator& sim);
ground_truth_t truth_message(std::int64_t utime, const Pose& pose_i, const Pose& pose_j);
// The runner's current estimate, with its last advance()'s range update.
relative_estimate_t estimate_message(const EstimatorRunner& runner);
relative_estimate_t estimate_message(std::int64_t utime, const State& x, const Covariance& P,
                                     int hypotheses, const MeasurementUpdate& update);
// robot 0 = i, 1 = j: that robot's part of the measured velocities and its height.
odometry_t odometry_message(std::int64_t utime, int robot, const Measurements& m);
odometry_t odometry_message(std::int64_t utime, int robot, double vx, double vy, double yaw_rate,
                            double height);
range_t range_message(std::int64_t utime, double range);
velocity_command_t command_message(std::int64_t utime, const Input& u);
Input command_input(const velocity_command_t& m);
controller_status_t status_message(std::int64_t utime, const std::string& controller,
                                   const ControllerStatus& s);
formation_reference_t reference_message(std::int64_t utime, const Task& task, double t);

// --- Checking ------------------------------------------------------------------------------
// A UWB range above this (m) is impossible: invalid_reason() and the CSV reader reject it.
inline constexpr double kMaxRange = 1e5;

// "" when the message is usable, otherwise why not (non-finite field, negative range, ...).
// Every message needs utime >= 0.
std::string invalid_reason(const odometry_t& m);
std::string invalid_reason(const range_t& m);
std::string invalid_reason(const velocity_command_t& m);
std::string invalid_reason(const relative_estimate_t& m);
std::string invalid_reason(const formation_reference_t& m);
std::string invalid_reason(const ground_truth_t& m);

// --- Decoding ------------------------------------------------------------------------------
// Decodes `size` bytes into `out`. False when the bytes are not exactly one message of that
// type: wrong fingerprint, too short or too long, or a field the lcm-gen decoder rejects or
// throws on. (A string length field <= 0 is rejected by the generated code as obsloc builds
// it: lcmtypes/patch_cpp_string_decode.cmake; unpatched, INT32_MIN read past the buffer.)
template <class Msg>
bool decode_message(const void* data, std::size_t size, Msg& out) noexcept {
  if (data == nullptr || size == 0 || size > 0x7fffffff) return false;
  try {
    const int n = out.decode(data, 0, static_cast<int>(size));
    return n >= 0 && static_cast<std::size_t>(n) == size;
  } catch (const std::exception&) {
    return false;
  } catch (...) {
    return false;
  }
}

}  // namespace obsloc
