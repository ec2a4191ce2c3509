// A swarm's flight (3 to 8 robots) as a flight CSV (docs/flight-csv.md, "M robots"): one row
// per time, the columns of robot k suffixed with its index (vx_k, vy_k, r_k, h_k; ground truth
// x_k, y_k, yaw_k, z_k) and one column per ranging pair (range_k_l, k < l). A plain table that
// can be written by hand from any recording; `obsloc export-csv` writes one from a swarm's LCM
// log and reading it back gives the same SwarmFlightLog samples bit for bit. Two robots keep
// the two-robot format (flight_log.hpp).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "obsloc/io/flight_log.hpp"
#include "obsloc/io/swarm_flight_log.hpp"

namespace obsloc {

// True if the file's header (its first line that is neither blank nor a comment) has a
// column vx_<digits> and no column vix: the swarm's format, not the pair's. False for a file
// that cannot be opened (the reader then says so).
bool is_swarm_flight_csv(const std::string& path);
bool is_swarm_flight_csv(std::istream& in);

// Reads a swarm flight CSV. The robot count is 1 + the highest k of the vx_k columns (3..8).
// A robot's sample has odometry when any of its cells is filled (an empty one holds that
// column's last value, 0 before the first); a row's ranges are in pair order (0-1, 0-2, ...,
// 1-2, ...); ground truth is every robot's pose or none, the relative truth computed from the
// poses as the simulator does. Throws FlightLogError naming the file, line, column (field)
// and value; with options.skip_invalid, bad rows are skipped and bad cells read as missing,
// both counted in stats (as read_flight_csv does).
SwarmFlightLog read_swarm_flight_csv(const std::string& path, const CsvReadOptions& options = {});
SwarmFlightLog read_swarm_flight_csv(std::istream& in, const std::string& source,
                                     const CsvReadOptions& options = {});

// Writes the samples with shortest round-trip numbers: t, each robot's four odometry columns,
// a range column for every pair with a range in the log (range_0_1 if none), and every
// robot's pose when any sample has truth. Throws FlightLogError for a log that the format
// cannot hold: fewer than 3 or more than 8 robots, two ranges of one pair at one time.
void write_swarm_flight_csv(const SwarmFlightLog& log, std::ostream& out);
void write_swarm_flight_csv(const SwarmFlightLog& log, const std::string& path);

// The header write_swarm_flight_csv() writes for `robots` robots, these pairs and truth.
std::vector<std::string> swarm_flight_csv_columns(int robots, const std::vector<RobotPair>& pairs,
                                                  bool truth);

}  // namespace obsloc
