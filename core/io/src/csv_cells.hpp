// Private to io: the cells of a flight CSV line (docs/flight-csv.md, "Layout"), shared by the
// two-robot reader (flight_log.cpp) and the swarm's (swarm_flight_csv.cpp): splitting a line,
// reading a number cell, writing a double so that it reads back to the same bits.
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "obsloc/io/column_map.hpp"

namespace obsloc::csv {

// The longest line a flight CSV may hold, in bytes (without its end). A swarm row of 8
// robots with every column is about 3 KB; a longer line is not a row (a binary file, a run of
// NUL bytes, a file with no line ends) and is not read into memory.
inline constexpr std::size_t kMaxLineBytes = 65536;

// The next line of `in` into `line`, without its end: "\n", "\r\n" or a lone "\r" (old Mac
// and some loggers' line ends); on the first line (`line_no` 0) a UTF-8 byte-order mark is
// dropped. Counts the line in `line_no`; false at the end of the input. A line longer than
// kMaxLineBytes throws FlightLogError "SOURCE:LINE: line longer than 65536 bytes ...: not a
// flight CSV row; it starts 'BYTES'" (printable(), below) after reading kMaxLineBytes + 1 of
// its bytes; `source` names the input in it (empty: "line N: ...").
bool read_line(std::istream& in, std::string& line, long& line_no, const std::string& source = "");

// `s` as a message quotes it: bytes outside printable ASCII as \xNN (\r, \n, \t as such),
// cut after about `max_chars` characters with "... (N bytes)" (`with_size` false: "..."): a
// binary or huge cell, header or line never reaches the terminal raw or whole.
std::string printable(const std::string& s, std::size_t max_chars = 80, bool with_size = true);

// `s` without leading and trailing blanks (spaces, tabs).
std::string trim(const std::string& s);

// The comma-separated fields of a line, each trimmed (no quoting: a field holds no comma).
// Another delimiter (a column map's): split on it; kWhitespace: on runs of blanks, leading and
// trailing ones ignored, so no field is empty.
std::vector<std::string> split_fields(const std::string& line,
                                      CsvDelimiter delimiter = CsvDelimiter::kComma);

// A cell's number: nullopt if the cell is empty. Decimal floating point with an optional '+';
// "nan" and "inf" are read (for the caller to reject), a value too large reads as +-inf and
// one too small as 0 or a subnormal. Throws std::invalid_argument("not a number") otherwise.
std::optional<double> parse_number(const std::string& cell);

// The same in SI for a cell written in `unit` (column_map.hpp): a finite value is the double
// nearest the cell's decimal value times 10^unit.decimal_exponent (the exponent is shifted in
// the text, so "2310.5" mm reads as the very double "2.3105" m does); degrees are multiplied by
// pi/180 in extended precision (long double) and then rounded, so that a degree value written
// with enough digits reads back to the radian double it came from. NaN, inf, empty and invalid
// cells as parse_number().
std::optional<double> parse_number(const std::string& cell, const ColumnUnit& unit);

// A row's time cell (`t`, seconds) as whole microseconds, or the problem with it ("missing
// time", "not a number", "time must be finite", "time out of range (|t| > 1e12 s)").
struct TimeCell {
  std::int64_t utime = 0;
  std::string problem;  // empty: utime is valid
};
TimeCell read_time(const std::string& cell);
// A time cell in `unit` (s, ms, us, ns), converted to seconds as parse_number(cell, unit)
// does, then to microseconds as above: "10" ms gives the utime "0.01" s gives.
TimeCell read_time(const std::string& cell, const ColumnUnit& unit);

// Why a row at `utime` cannot follow the previous row's (`prev_utime`, written `prev_t` on
// line `prev_line`): "non-monotonic time" (not after it) or "time jump" (more than the
// estimator's longest prediction, 3600 s, after it). Empty reason: it can.
struct TimeOrder {
  std::string reason;  // the skip count's key
  std::string detail;  // the message's text after the cell
};
TimeOrder time_order(std::int64_t utime, std::int64_t prev_utime, const std::string& prev_t,
                     long prev_line);

// The shortest decimal text that parse_number() reads back to the same double.
std::string shortest(double v);

}  // namespace obsloc::csv
