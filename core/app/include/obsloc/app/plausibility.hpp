// Plausibility warnings on a recording before replay (docs/replay.md): the common mistakes
// that give exit 0 and nonsense, caught from the data themselves and reported as warnings, not
// errors: ranges in millimetres or centimetres (a median above 100 m; ranges changing faster
// than the recorded velocities allow), velocities above 20 m/s (mm/s?), yaw rates that look
// like degrees per second. Each warning names the column and its evidence, once.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_log.hpp"

namespace obsloc {

// The thresholds (docs/replay.md, "Plausibility warnings").
inline constexpr double kPlausibleMedianRange = 100.0;    // m
inline constexpr double kPlausibleSpeed = 20.0;           // m/s, |vx| or |vy|
inline constexpr double kPlausibleYawRateP99 = 6.283185307179586;  // rad/s: a turn per second
inline constexpr double kImplausibleRangeRateShare = 0.1;  // of consecutive range pairs

// One robot's recorded motion, a value per sample (held values: the last one; missing before
// the first), with the names the input gives its columns.
struct PlausibilityRobot {
  std::string vx_name, vy_name, yaw_rate_name;
  std::vector<std::optional<double>> vx, vy, yaw_rate, height;
  std::vector<std::optional<double>> truth_yaw;  // world yaw (rad) where the input has truth
};

// The ranges of one pair of robots: (sample index, value) in time order.
struct PlausibilityRanges {
  std::string name;
  int a = 0, b = 1;  // robot indices into PlausibilityInput::robots
  std::vector<std::pair<std::size_t, double>> values;
};

struct PlausibilityInput {
  std::string noun = "column";      // how messages call a column: "column" (CSV), "field" (LCM)
  std::vector<std::int64_t> utime;  // per sample
  std::vector<PlausibilityRobot> robots;
  std::vector<PlausibilityRanges> ranges;
};

struct PlausibilityWarning {
  std::string check;   // "range_median", "range_rate", "speed", "yaw_rate_magnitude", "yaw_rate_vs_truth"
  std::string column;  // the input's name of the column
  std::string message; // "column 'range': median 2310 (> 100 m): millimetres?"
};

// `range_std`: the configured range noise (ekf.range_std, m), allowed between consecutive
// ranges. At most one warning per check and column.
std::vector<PlausibilityWarning> check_plausibility(const PlausibilityInput& input, double range_std);

// Maps a flight-CSV field ("vix", "range", "vx_1", "range_0_2") to the input's own name of
// it: a column map's column, an LCM log's channel field.
using FieldNames = std::function<std::string(const std::string& field)>;

// The input of a pair's recording (robots i, j) and of a swarm's (robots 0..M-1). Without
// `names`, the fields are named as the recording's format has them: a CSV's columns, an LCM
// log's channel fields ("ODOMETRY_I.vx", "RANGE.range 0-1").
PlausibilityInput plausibility_input(const FlightLog& log, const FieldNames& names = {});
PlausibilityInput plausibility_input(const SwarmFlightLog& log, const FieldNames& names = {});

// Its JSON for replay.json: {"warnings": N, "messages": [...], "checks": [...]}.
nlohmann::ordered_json to_json(const std::vector<PlausibilityWarning>& w);

}  // namespace obsloc
