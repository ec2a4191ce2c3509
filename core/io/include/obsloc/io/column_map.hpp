// A column map (docs/flight-csv.md, "Another logger's columns: a column map"): how a pair's
// recording from another logger names the flight-CSV fields (t, vix, ..., yawj), in which
// units it writes them and which delimiter separates its cells, read from a YAML file. The
// flight-CSV reader applies it (CsvReadOptions::columns in flight_log.hpp), so such a file
// replays without a converter. Fields the map does not name keep their own name and SI unit.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace obsloc {

// What separates the cells of a line.
enum class CsvDelimiter {
  kComma,      // ","  (the flight CSV's own)
  kSemicolon,  // ";"
  kTab,        // "\t"
  kWhitespace  // runs of spaces and tabs: no cell can be empty (docs/flight-csv.md)
};

// The map's name of a delimiter ("comma", "semicolon", "tab", "whitespace").
const char* delimiter_name(CsvDelimiter d);

// The unit of one field as a file writes it: the value in SI is the cell's decimal value times
// 10^decimal_exponent (exact: the power of ten is applied to the decimal text before it is
// rounded to a double), times pi/180 for degrees.
struct ColumnUnit {
  std::string name;          // as the map writes it ("mm/s"); the SI unit's ("m/s") if not mapped
  int decimal_exponent = 0;  // mm: -3, cm/s: -2, ms: -3, us: -6, ns: -9
  bool degrees = false;      // deg, deg/s
  bool is_si() const { return decimal_exponent == 0 && !degrees; }
};

// One field the map names.
struct MappedColumn {
  std::string field;  // the flight-CSV field: "t", "vix", ..., "yawj"
  std::string name;   // the file's column name of it
  ColumnUnit unit;
  std::string where;  // MAP:LINE of its entry, for messages
};

struct ColumnMap {
  std::string source;  // the map file, for messages
  CsvDelimiter delimiter = CsvDelimiter::kComma;
  std::vector<MappedColumn> columns;  // the mapped fields, in the map's order

  // The entry of a field, or nullptr if the map does not name it.
  const MappedColumn* find(const std::string& field) const;
  // The file's column name of a field (its own name if not mapped; any string passes through).
  std::string column_name(const std::string& field) const;
  // A field's unit in the file (the SI unit if not mapped). Throws std::out_of_range for a
  // name that is not a flight-CSV field.
  ColumnUnit unit(const std::string& field) const;
  // For replay.json input.column_map: file, delimiter, {field: {name, unit}}.
  nlohmann::ordered_json to_json() const;
};

// The units a field can be written in, SI first ("m", "cm", "mm" for range); empty for a name
// that is not a flight-CSV field.
std::vector<std::string> units_of_field(const std::string& field);

// Reads and validates a column map. Throws ConfigError (config.hpp; exit 2) naming MAP:LINE,
// the key and the value: a file that cannot be read, is empty or not YAML; an unknown top-level
// or entry key, a key given twice; an unknown delimiter; a field that is not a flight-CSV
// field; a name that is not a non-empty text (a list, a mapping, null), has surrounding blanks
// or the delimiter in it; an unknown unit or one that does not fit the field (deg for range);
// two fields on one column (also a mapped name equal to an unmapped field's own name).
ColumnMap read_column_map(const std::string& path);
ColumnMap parse_column_map(const std::string& yaml_text, const std::string& source);

}  // namespace obsloc
