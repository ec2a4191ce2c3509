// Private to io: obsloc's records (records.hpp) as the generated LCM messages and back, the
// checks every received or logged message passes, and decoding that never throws. The
// trial's writer, the live bus and the log reader all go through these, so every producer
// fills a message the same way and every consumer rejects the same bad input.
#pragma once

#include <cstddef>
#include <exception>
#include <string>

#include "obsloc/io/records.hpp"
#include "obsloc/io/swarm_records.hpp"

#include "obsloc/controller_status_t.hpp"
#include "obsloc/formation_reference_t.hpp"
#include "obsloc/ground_truth_t.hpp"
#include "obsloc/odometry_t.hpp"
#include "obsloc/range_t.hpp"
#include "obsloc/relative_estimate_t.hpp"
#include "obsloc/swarm_command_t.hpp"
#include "obsloc/swarm_estimate_t.hpp"
#include "obsloc/swarm_truth_t.hpp"
#include "obsloc/trial_meta_t.hpp"
#include "obsloc/velocity_command_t.hpp"

namespace obsloc {

// The message type that carries each record.
template <class Record> struct MessageOf;
template <> struct MessageOf<RunMeta> { using type = trial_meta_t; };
template <> struct MessageOf<OdometryRecord> { using type = odometry_t; };
template <> struct MessageOf<RangeRecord> { using type = range_t; };
template <> struct MessageOf<TruthRecord> { using type = ground_truth_t; };
template <> struct MessageOf<EstimateRecord> { using type = relative_estimate_t; };
template <> struct MessageOf<CommandRecord> { using type = velocity_command_t; };
template <> struct MessageOf<StatusRecord> { using type = controller_status_t; };
template <> struct MessageOf<ReferenceRecord> { using type = formation_reference_t; };
template <> struct MessageOf<SwarmEstimateRecord> { using type = swarm_estimate_t; };
template <> struct MessageOf<SwarmTruthRecord> { using type = swarm_truth_t; };
template <> struct MessageOf<SwarmCommandRecord> { using type = swarm_command_t; };

// --- Records to messages and back (every value copied as it is) ----------------------------
trial_meta_t to_message(const RunMeta& r);
odometry_t to_message(const OdometryRecord& r);
range_t to_message(const RangeRecord& r);
ground_truth_t to_message(const TruthRecord& r);
relative_estimate_t to_message(const EstimateRecord& r);
velocity_command_t to_message(const CommandRecord& r);
controller_status_t to_message(const StatusRecord& r);
formation_reference_t to_message(const ReferenceRecord& r);
swarm_estimate_t to_message(const SwarmEstimateRecord& r);
swarm_truth_t to_message(const SwarmTruthRecord& r);
swarm_command_t to_message(const SwarmCommandRecord& r);

RunMeta to_record(const trial_meta_t& m);
OdometryRecord to_record(const odometry_t& m);
RangeRecord to_record(const range_t& m);
TruthRecord to_record(const ground_truth_t& m);
EstimateRecord to_record(const relative_estimate_t& m);
CommandRecord to_record(const velocity_command_t& m);
StatusRecord to_record(const controller_status_t& m);
ReferenceRecord to_record(const formation_reference_t& m);
SwarmEstimateRecord to_record(const swarm_estimate_t& m);
SwarmTruthRecord to_record(const swarm_truth_t& m);
SwarmCommandRecord to_record(const swarm_command_t& m);

// --- Checking ------------------------------------------------------------------------------
// "" when the message is usable, otherwise why not (non-finite field, negative range, ...).
// Every message needs utime >= 0; a range is between two robots 0 <= from < to < 8 (the
// pair's readers also require 0-1). TRIAL_META and CONTROLLER_STATUS carry nothing to check.
std::string invalid_reason(const odometry_t& m);
std::string invalid_reason(const range_t& m);
std::string invalid_reason(const velocity_command_t& m);
std::string invalid_reason(const relative_estimate_t& m);
std::string invalid_reason(const formation_reference_t& m);
std::string invalid_reason(const ground_truth_t& m);
std::string invalid_reason(const swarm_estimate_t& m);
std::string invalid_reason(const swarm_truth_t& m);
std::string invalid_reason(const swarm_command_t& m);
inline std::string invalid_reason(const trial_meta_t&) { return ""; }
inline std::string invalid_reason(const controller_status_t&) { return ""; }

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
