// A recorded swarm flight (sim.robots > 2) read from an LCM event log: every robot's odometry
// (ODOMETRY_I, ODOMETRY_J, ODOMETRY_J2, ...), the ranges of any pair (RANGE) and, from a
// simulation, SWARM_GROUND_TRUTH, grouped by the messages' own utime, and the recorded
// SWARM_ESTIMATE messages (a trial's or a live estimator's) as they are. Bad or undecodable
// messages are counted and skipped as in the pair's reader (flight_log.hpp); so is a range with a
// robot that has no odometry in the log.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/io/swarm_records.hpp"
#include "obsloc/model/swarm.hpp"

namespace obsloc {

struct SwarmFlightSample {
  std::int64_t utime = 0;
  std::vector<std::optional<OdometryRecord>> odometry;  // per robot
  std::vector<RangeRecord> ranges;                       // in log order
  std::optional<SwarmTruthRecord> truth;
};

struct SwarmFlightLog {
  std::string source;
  int robots = 0;                        // 1 + the highest robot id heard
  std::optional<RunMeta> meta;
  std::vector<SwarmFlightSample> samples;  // strictly increasing utime
  std::vector<SwarmEstimateRecord> estimates;  // SWARM_ESTIMATE in log order
  FlightLogStats stats;
  bool has_truth() const;
};

// True if the log holds a swarm's channels (SWARM_* or ODOMETRY_J2 and above) in its first
// 10000 events.
bool is_swarm_lcm_log(const std::string& path);

// Throws FlightLogError if the file cannot be opened or holds no usable odometry.
SwarmFlightLog read_swarm_lcm_log(const std::string& path);

}  // namespace obsloc
