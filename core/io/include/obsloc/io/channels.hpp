// obsloc's LCM channel names (lcmtypes/README.md) and the channel each record goes to.
#pragma once

#include <string>

#include "obsloc/io/records.hpp"
#include "obsloc/io/swarm_records.hpp"

namespace obsloc::channel {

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
// The swarm (sim.robots > 2); its odometry is ODOMETRY_I, ODOMETRY_J, ODOMETRY_J2, ...
inline constexpr const char* kSwarmEstimate = "SWARM_ESTIMATE";
inline constexpr const char* kSwarmGroundTruth = "SWARM_GROUND_TRUTH";
inline constexpr const char* kSwarmCommand = "SWARM_COMMAND";
// Replay's what-if controller on a swarm recording: every robot's velocity it would have
// commanded (its reports go to WHATIF_CONTROLLER_STATUS, as the pair's).
inline constexpr const char* kWhatIfSwarmCommand = "WHATIF_SWARM_COMMAND";

// Robot r's odometry channel: ODOMETRY_I (r = 0), ODOMETRY_J (1), ODOMETRY_J<r> (r >= 2).
std::string odometry(int robot);

// The channel a record is published on unless told otherwise.
inline const char* of(const RunMeta&) { return kTrialMeta; }
std::string of(const OdometryRecord& r);
inline const char* of(const RangeRecord&) { return kRange; }
inline const char* of(const TruthRecord&) { return kGroundTruth; }
inline const char* of(const EstimateRecord&) { return kRelativeEstimate; }
inline const char* of(const CommandRecord&) { return kVelocityCommand; }
inline const char* of(const StatusRecord&) { return kControllerStatus; }
inline const char* of(const ReferenceRecord&) { return kFormationReference; }
inline const char* of(const SwarmEstimateRecord&) { return kSwarmEstimate; }
inline const char* of(const SwarmTruthRecord&) { return kSwarmGroundTruth; }
inline const char* of(const SwarmCommandRecord&) { return kSwarmCommand; }

}  // namespace obsloc::channel
