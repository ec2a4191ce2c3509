// obsloc's LCM channel names (lcmtypes/README.md) and the channel each record goes to.
#pragma once

#include "obsloc/io/records.hpp"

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

// The channel a record is published on unless told otherwise.
inline const char* of(const RunMeta&) { return kTrialMeta; }
inline const char* of(const OdometryRecord& r) { return r.robot == 0 ? kOdometryI : kOdometryJ; }
inline const char* of(const RangeRecord&) { return kRange; }
inline const char* of(const TruthRecord&) { return kGroundTruth; }
inline const char* of(const EstimateRecord&) { return kRelativeEstimate; }
inline const char* of(const CommandRecord&) { return kVelocityCommand; }
inline const char* of(const StatusRecord&) { return kControllerStatus; }
inline const char* of(const ReferenceRecord&) { return kFormationReference; }

}  // namespace obsloc::channel
