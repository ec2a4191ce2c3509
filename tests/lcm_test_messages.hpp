// Test-side builders of raw LCM messages (the tests play the other end of a bus or write
// logs by hand, bad ones included), through io's own record-to-message conversion.
#pragma once

#include <cstdint>

#include "lcm_messages.hpp"

namespace obsloc::test {

inline odometry_t odometry_message(std::int64_t utime, int robot, double vx, double vy,
                                   double yaw_rate, double height) {
  return to_message(OdometryRecord{utime, robot, vx, vy, yaw_rate, height});
}
inline range_t range_message(std::int64_t utime, double range) {
  return to_message(RangeRecord{utime, 0, 1, range});
}
inline velocity_command_t command_message(std::int64_t utime, const Input& u) {
  return to_message(CommandRecord{utime, u});
}
inline Input command_input(const velocity_command_t& m) { return to_record(m).u; }

}  // namespace obsloc::test
