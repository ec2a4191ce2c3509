// Splitting flight-CSV lines and converting their number cells.
#include "csv_cells.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "obsloc/estimation/estimator.hpp"
#include "obsloc/io/flight_log.hpp"

namespace obsloc::csv {

bool read_line(std::istream& in, std::string& line, long& line_no, const std::string& source) {
  line.clear();
  std::streambuf* buf = in.rdbuf();
  using traits = std::istream::traits_type;
  if (!buf) {
    in.setstate(std::ios::badbit);
    return false;
  }
  traits::int_type c = buf->sbumpc();
  if (traits::eq_int_type(c, traits::eof())) {
    in.setstate(std::ios::eofbit | std::ios::failbit);
    return false;
  }
  while (!traits::eq_int_type(c, traits::eof()) && c != '\n' && c != '\r') {
    if (line.size() == kMaxLineBytes) {
      // line_no + 1: the line being read. Its first bytes say what the file is.
      const std::string where = source.empty() ? fmt::format("line {}", line_no + 1)
                                               : fmt::format("{}:{}", source, line_no + 1);
      throw FlightLogError(fmt::format("{}: line longer than {} bytes (a flight CSV row is at "
                                       "most a few KB): not a flight CSV row; it starts '{}'",
                                       where, kMaxLineBytes, printable(line, 40, false)));
    }
    line.push_back(traits::to_char_type(c));
    c = buf->sbumpc();
  }
  if (traits::eq_int_type(c, traits::eof())) in.setstate(std::ios::eofbit);
  if (c == '\r' && traits::eq_int_type(buf->sgetc(), traits::to_int_type('\n'))) buf->sbumpc();
  if (line_no == 0 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
  ++line_no;
  return true;
}

std::string printable(const std::string& s, std::size_t max_chars, bool with_size) {
  std::string out;
  std::size_t k = 0;
  for (; k < s.size() && out.size() < max_chars; ++k) {
    const auto c = static_cast<unsigned char>(s[k]);
    if (c == '\r') out += "\\r";
    else if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c > 0x7e) out += fmt::format("\\x{:02X}", c);
    else out += static_cast<char>(c);
  }
  if (k < s.size()) out += with_size ? fmt::format("... ({} bytes)", s.size()) : "...";
  return out;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_fields(const std::string& line, CsvDelimiter delimiter) {
  std::vector<std::string> out;
  if (delimiter == CsvDelimiter::kWhitespace) {
    std::size_t start = line.find_first_not_of(" \t");
    while (start != std::string::npos) {
      const auto end = line.find_first_of(" \t", start);
      out.push_back(line.substr(start, end == std::string::npos ? std::string::npos : end - start));
      start = end == std::string::npos ? end : line.find_first_not_of(" \t", end);
    }
    if (out.empty()) out.emplace_back();  // a blank line: one empty field, as with a comma
    return out;
  }
  const char sep = delimiter == CsvDelimiter::kTab ? '\t' : delimiter == CsvDelimiter::kSemicolon ? ';' : ',';
  std::size_t start = 0;
  while (true) {
    const auto at = line.find(sep, start);
    if (at == std::string::npos) {
      out.push_back(trim(line.substr(start)));
      break;
    }
    out.push_back(trim(line.substr(start, at - start)));
    start = at + 1;
  }
  return out;
}

std::optional<double> parse_number(const std::string& cell) {
  if (cell.empty()) return std::nullopt;
  const char* b = cell.data();
  const char* e = cell.data() + cell.size();
  if (*b == '+') ++b;
  double v = 0.0;
  const auto r = std::from_chars(b, e, v);
  if (r.ec == std::errc::result_out_of_range && r.ptr == e) {
    // Overflow (-> +-inf, rejected later) or underflow (-> 0 or a subnormal): strtod says which.
    return std::strtod(std::string(b, e).c_str(), nullptr);
  }
  if (r.ec != std::errc() || r.ptr != e) throw std::invalid_argument("not a number");
  return v;
}

std::optional<double> parse_number(const std::string& cell, const ColumnUnit& unit) {
  const std::optional<double> v = parse_number(cell);  // the cell is a number (or empty) ...
  if (!v || !std::isfinite(*v) || unit.is_si()) return v;
  const std::string body = cell[0] == '+' ? cell.substr(1) : cell;
  if (unit.degrees) {
    constexpr long double kRadPerDeg = 3.141592653589793238462643383279502884L / 180.0L;
    long double deg = 0.0L;
    const auto r = std::from_chars(body.data(), body.data() + body.size(), deg);
    if (r.ec != std::errc()) return *v * static_cast<double>(kRadPerDeg);  // beyond long double
    return static_cast<double>(deg * kRadPerDeg);
  }
  // ... so its text is a decimal mantissa with an optional exponent: shift the exponent.
  const auto e_at = body.find_first_of("eE");
  long long exponent = 0;
  if (e_at != std::string::npos) {
    std::string digits = body.substr(e_at + 1);
    if (!digits.empty() && digits[0] == '+') digits.erase(0, 1);
    const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), exponent);
    // An exponent beyond long long: the value underflowed to 0 already (overflow is inf).
    if (r.ec != std::errc() || r.ptr != digits.data() + digits.size()) return v;
  }
  return parse_number(fmt::format("{}e{}", body.substr(0, e_at), exponent + unit.decimal_exponent));
}

namespace {
TimeCell time_cell(const std::function<std::optional<double>()>& parse) {
  TimeCell out;
  try {
    const std::optional<double> t = parse();
    if (!t) out.problem = "missing time";
    else if (!std::isfinite(*t)) out.problem = "time must be finite";
    else if (std::abs(*t) > 1e12) out.problem = "time out of range (|t| > 1e12 s)";
    else out.utime = std::llround(*t * 1e6);
  } catch (const std::invalid_argument&) {
    out.problem = "not a number";
  }
  return out;
}
}  // namespace

TimeCell read_time(const std::string& cell) {
  return time_cell([&] { return parse_number(cell); });
}

TimeCell read_time(const std::string& cell, const ColumnUnit& unit) {
  return time_cell([&] { return parse_number(cell, unit); });
}

TimeOrder time_order(std::int64_t utime, std::int64_t prev_utime, const std::string& prev_t,
                     long prev_line) {
  TimeOrder out;
  if (utime <= prev_utime) {
    out.reason = "non-monotonic time";
    out.detail = fmt::format("{}: not after {} (line {})", out.reason, prev_t, prev_line);
  } else if (utime - prev_utime > kMaxPredictionIntervalUs) {
    out.reason = "time jump";
    out.detail = fmt::format("{}: {} s after {} (line {}), more than 3600 s", out.reason,
                             (utime - prev_utime) / 1'000'000, prev_t, prev_line);
  }
  return out;
}

// fmt's default format of a double is the shortest representation that round-trips.
std::string shortest(double v) { return fmt::format("{}", v); }

}  // namespace obsloc::csv
