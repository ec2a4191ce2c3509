// Recorded flights for replay: read from an LCM event log (a sim log, an `obsloc live`
// recording, lcm-logger's output) or from a flight CSV (docs/flight-csv.md), and written
// back as a flight CSV (`obsloc export-csv`).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "obsloc/io/column_map.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/model/types.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {

// One robot's odometry at a sample; every value may be missing (CSV: an empty cell).
struct OdometryReading {
  std::optional<double> vx, vy, yaw_rate, height;  // m/s, m/s, rad/s, m
  bool any() const { return vx || vy || yaw_rate || height; }
};

// The relative truth at a sample and, when known, both world poses.
struct TruthSample {
  State relative = State::Zero();  // [x, y, psi wrapped]
  bool has_poses = false;
  Pose pose_i, pose_j;
};

// What was measured at one time. The velocities describe the interval that ends here (the
// simulator's convention: odometry at step k+1 is the motion over step k -> k+1).
struct FlightSample {
  std::int64_t utime = 0;            // microseconds
  OdometryReading odometry[2];       // robot i, robot j
  std::optional<double> range;       // m
  std::optional<TruthSample> truth;
};

// What the reader found besides the samples.
struct FlightLogStats {
  std::string format;                          // "lcm" or "csv"
  long lines = 0;                              // CSV data lines read / LCM events read
  std::map<std::string, long> skipped_rows;    // CSV rows dropped, by reason (lenient mode)
  std::map<std::string, long> skipped_values;  // CSV cells dropped as missing, by reason
  std::map<std::string, long> malformed;       // LCM events that do not decode, by channel
  std::map<std::string, long> invalid;         // LCM messages failing invalid_reason(), by channel
  std::map<std::string, long> duplicates;      // a second message for the same channel and time
  std::map<std::string, long> other_channels;  // channels replay does not use, counted
  std::vector<std::string> ignored_columns;    // CSV columns that are not in the format
  std::vector<std::string> warnings;           // first few skip messages (file:line: ..., LCM:
                                               // file: byte N / event K (byte N) on CHANNEL: ...)
  bool truncated = false;                      // LCM log ended inside an event
  struct Damage {                              // LCM log: a cut or corrupt stretch
    std::int64_t offset = 0;                   //   first bad byte
    long events_before = 0;                    //   whole events read before it
    std::int64_t skipped = 0;                  //   bytes skipped
    bool at_end = false;                       //   true: the log ends there (truncated)
    std::string what;                          //   what was wrong
  };
  std::vector<Damage> damage;                  // in file order (replay.json input.damage)
  nlohmann::ordered_json to_json() const;
};

struct FlightLog {
  std::string source;                  // file name, for messages
  std::vector<FlightSample> samples;   // strictly increasing utime
  std::optional<RunMeta> meta;         // TRIAL_META of an LCM log
  // Recorded controller output of an LCM log (kept for metrics and passed through replay).
  std::vector<CommandRecord> commands;
  std::vector<StatusRecord> statuses;
  std::vector<ReferenceRecord> references;
  // Recorded RELATIVE_ESTIMATE of an LCM log (replay makes its own; `obsloc live` evaluates these).
  std::vector<EstimateRecord> estimates;
  FlightLogStats stats;
  bool has_truth() const;
};

// A flight file that cannot be used: names the file, line, column and value.
class FlightLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CsvReadOptions {
  // false (default): any invalid value, non-monotonic time or short/long row is an error.
  // true: invalid cells are treated as missing, bad rows are skipped; both are counted.
  bool skip_invalid = false;
  // Another logger's names, units and delimiter (column_map.hpp); none: the format's own.
  // The pair's reader only: the swarm's and the LCM reader refuse a map (FlightLogError).
  std::optional<ColumnMap> columns;
};

// True if the file starts with the LCM event-log sync word, or (a damaged first event) holds
// binary bytes and a sync word within its first 64 KiB.
bool is_lcm_log(const std::string& path);

// Reads an LCM event log: ODOMETRY_I/J, RANGE and GROUND_TRUTH grouped by the messages' own
// utime (not the log's receive timestamps); TRIAL_META, VELOCITY_COMMAND, CONTROLLER_STATUS
// FORMATION_REFERENCE and RELATIVE_ESTIMATE kept; other channels counted and ignored.
// Undecodable or invalid messages are counted and skipped (the first few named in
// stats.warnings with their event number, byte offset and channel). A cut or corrupt
// stretch is skipped to the next good event and listed in stats.damage (event_log.hpp).
// Throws FlightLogError if the file cannot be opened or holds no usable odometry.
FlightLog read_lcm_flight_log(const std::string& path);

// Reads a flight CSV (docs/flight-csv.md), through options.columns if given: the header's
// names are the map's, cells are converted from the map's units to SI as they are read
// (csv_cells.hpp), and messages name the file's own columns. Throws FlightLogError (also for a
// column the map names that the header lacks, naming the CSV, the map and its line).
FlightLog read_flight_csv(const std::string& path, const CsvReadOptions& options = {});
FlightLog read_flight_csv(std::istream& in, const std::string& source,
                          const CsvReadOptions& options = {});

// Either of the above, by content (a column map with an LCM log: FlightLogError). A file named
// like an LCM log (.lcm, .lcmlog, lcmlog-DATE.NN) that is not one is a FlightLogError saying so,
// not read as a CSV.
FlightLog read_flight_log(const std::string& path, const CsvReadOptions& options = {});

// Writes samples as a flight CSV with shortest round-trip numbers (a re-read gives the very
// same doubles and utimes). Truth columns are written when any sample has poses. To a path:
// whole or not at all (atomic_file.hpp): on a failure (a full disk) nothing stays under
// either name and the std::runtime_error names PATH and the system's reason.
void write_flight_csv(const FlightLog& log, std::ostream& out);
void write_flight_csv(const FlightLog& log, const std::string& path);

// The CSV columns, in the order write_flight_csv() writes them.
const std::vector<std::string>& flight_csv_columns();

}  // namespace obsloc
