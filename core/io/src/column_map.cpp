// Reading a column map from YAML (yaml-cpp) and checking it field by field.
#include "obsloc/io/column_map.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "csv_cells.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {

// A map file is a few hundred bytes; a bigger file given by mistake is not read whole.
constexpr std::size_t kMaxMapBytes = 1 << 20;

struct UnitDef {
  const char* name;
  int decimal_exponent;
  bool degrees;
};

// What a field measures, with the units it may be written in (SI first).
struct Quantity {
  const char* what;
  std::vector<UnitDef> units;
};

const Quantity kTime{"a time", {{"s", 0, false}, {"ms", -3, false}, {"us", -6, false}, {"ns", -9, false}}};
const Quantity kVelocity{"a velocity", {{"m/s", 0, false}, {"cm/s", -2, false}, {"mm/s", -3, false}}};
const Quantity kYawRate{"a yaw rate", {{"rad/s", 0, false}, {"deg/s", 0, true}}};
const Quantity kLength{"a length", {{"m", 0, false}, {"cm", -2, false}, {"mm", -3, false}}};
const Quantity kAngle{"an angle", {{"rad", 0, false}, {"deg", 0, true}}};

struct FieldDef {
  const char* field;
  const Quantity* quantity;
};

// The flight-CSV fields (docs/flight-csv.md, "Columns"), in the format's order.
const FieldDef kFields[] = {
    {"t", &kTime},       {"vix", &kVelocity}, {"viy", &kVelocity}, {"ri", &kYawRate},
    {"hi", &kLength},    {"vjx", &kVelocity}, {"vjy", &kVelocity}, {"rj", &kYawRate},
    {"hj", &kLength},    {"range", &kLength}, {"xi", &kLength},    {"yi", &kLength},
    {"yawi", &kAngle},   {"xj", &kLength},    {"yj", &kLength},    {"yawj", &kAngle}};

const FieldDef* field_def(const std::string& field) {
  for (const FieldDef& f : kFields)
    if (field == f.field) return &f;
  return nullptr;
}

ColumnUnit si_unit(const FieldDef& f) {
  const UnitDef& u = f.quantity->units.front();
  return ColumnUnit{u.name, u.decimal_exponent, u.degrees};
}

std::string unit_list(const Quantity& q) {
  std::string s;
  for (const UnitDef& u : q.units) s += (s.empty() ? "" : ", ") + std::string(u.name);
  return s;
}

std::string where(const std::string& source, const YAML::Mark& mark) {
  if (mark.is_null()) return source;
  return fmt::format("{}:{}", source, mark.line + 1);
}

// A node as one short line for messages.
std::string text_of(const YAML::Node& n) {
  if (n.IsNull()) return "null";
  if (n.IsScalar()) return csv::printable(n.Scalar());
  YAML::Node flow = YAML::Clone(n);
  flow.SetStyle(YAML::EmitterStyle::Flow);
  YAML::Emitter e;
  e << flow;
  return csv::printable(e.c_str());
}

const struct {
  const char* name;
  CsvDelimiter delimiter;
} kDelimiters[] = {{"comma", CsvDelimiter::kComma},
                   {"semicolon", CsvDelimiter::kSemicolon},
                   {"tab", CsvDelimiter::kTab},
                   {"whitespace", CsvDelimiter::kWhitespace}};

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    throw ConfigError(fmt::format("{}: {}", where(source_, at.Mark()), what));
  }
  // A value's problem, at the value's line (an empty value, null: its key's line, for yaml-cpp
  // marks an implicit null where the next token starts).
  [[noreturn]] void fail(const YAML::Node& key, const YAML::Node& value, const std::string& what) const {
    fail(value.IsNull() ? key : value, what);
  }

  // The keys of a mapping, each once, each a name among `known`.
  void check_keys(const YAML::Node& map, const std::string& prefix,
                  const std::vector<std::string>& known) const {
    std::map<std::string, std::string> seen;
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) fail(kv.first, fmt::format("a key must be a name, got {}", text_of(kv.first)));
      const std::string key = kv.first.Scalar();
      const std::string path = prefix + key;
      if (const auto it = seen.find(key); it != seen.end()) {
        fail(kv.first, fmt::format("key '{}' is given twice (first at {})", path, it->second));
      }
      seen[key] = where(source_, kv.first.Mark());
      if (!known.empty() && std::find(known.begin(), known.end(), key) == known.end()) {
        fail(kv.first, fmt::format("unknown key '{}' (known here: {})", csv::printable(path),
                                   fmt::join(known, ", ")));
      }
    }
  }

  CsvDelimiter delimiter(const YAML::Node& n) const {
    if (n.IsScalar()) {
      for (const auto& d : kDelimiters)
        if (n.Scalar() == d.name) return d.delimiter;
    }
    fail(n, fmt::format("key 'delimiter': value '{}' is not one of: comma, semicolon, tab, whitespace",
                        text_of(n)));
  }

  std::string name(const YAML::Node& at, const YAML::Node& n, const std::string& key,
                   CsvDelimiter d) const {
    if (!n.IsScalar()) {
      fail(at, n, fmt::format("key '{}': value '{}' is not a column name (a text)", key, text_of(n)));
    }
    const std::string s = n.Scalar();
    if (s.empty()) fail(n, fmt::format("key '{}': the column name is empty", key));
    if (csv::trim(s) != s) {
      fail(n, fmt::format("key '{}': value '{}': a column name has no surrounding blanks "
                          "(the header's names are read without them)", key, csv::printable(s)));
    }
    const char* forbidden = d == CsvDelimiter::kComma       ? ","
                            : d == CsvDelimiter::kSemicolon ? ";"
                            : d == CsvDelimiter::kTab       ? "\t"
                                                            : " \t";
    if (s.find_first_of(forbidden) != std::string::npos) {
      fail(n, fmt::format("key '{}': value '{}' holds the delimiter ({}): no header cell can be it",
                          key, csv::printable(s), delimiter_name(d)));
    }
    return s;
  }

  ColumnUnit unit(const YAML::Node& at, const YAML::Node& n, const std::string& key,
                  const FieldDef& f) const {
    if (n.IsScalar()) {
      for (const UnitDef& u : f.quantity->units) {
        if (n.Scalar() == u.name) return ColumnUnit{u.name, u.decimal_exponent, u.degrees};
      }
    }
    // Say whether it is a unit at all (of another quantity) or not one obsloc knows.
    bool known = false;
    for (const Quantity* q : {&kTime, &kVelocity, &kYawRate, &kLength, &kAngle}) {
      for (const UnitDef& u : q->units) known = known || (n.IsScalar() && n.Scalar() == u.name);
    }
    fail(at, n, fmt::format("key '{}': value '{}' {} '{}' ({}: {})", key, text_of(n),
                        known ? "is not a unit of" : "is not a unit obsloc knows for", f.field,
                        f.quantity->what, unit_list(*f.quantity)));
  }

  ColumnMap parse(const std::string& text) const {
    ColumnMap map;
    map.source = source_;
    if (text.find_first_not_of(" \t\r\n") == std::string::npos) {
      throw ConfigError(fmt::format("{}: the column map is empty", source_));
    }
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw ConfigError(fmt::format("{}: not valid YAML: {}", where(source_, e.mark), e.msg));
    }
    if (root.IsNull()) throw ConfigError(fmt::format("{}: the column map holds no settings (only comments?)", source_));
    if (!root.IsMap()) {
      fail(root, fmt::format("expected a mapping (delimiter:, columns:), got {}", text_of(root)));
    }
    check_keys(root, "", {"delimiter", "columns"});
    if (const YAML::Node d = root["delimiter"]) map.delimiter = delimiter(d);
    const YAML::Node columns = root["columns"];
    if (!columns) return map;
    if (!columns.IsMap()) {
      fail(columns, fmt::format("key 'columns': expected a mapping of flight-CSV fields "
                                "(t:, vix:, ..., range:, ...), got {}", text_of(columns)));
    }
    std::vector<std::string> fields;
    for (const FieldDef& f : kFields) fields.emplace_back(f.field);
    check_keys(columns, "columns.", fields);
    for (const auto& kv : columns) {
      const FieldDef& f = *field_def(kv.first.Scalar());
      const std::string key = std::string("columns.") + f.field;
      MappedColumn c;
      c.field = f.field;
      c.name = f.field;
      c.unit = si_unit(f);
      c.where = where(source_, kv.first.Mark());
      const YAML::Node& v = kv.second;
      if (v.IsScalar()) {  // the short form: `vix: vel_x_a`
        c.name = name(kv.first, v, key, map.delimiter);
      } else if (v.IsMap()) {
        check_keys(v, key + ".", {"name", "unit"});
        if (v.size() == 0) fail(v, fmt::format("key '{}': give name:, unit: or both", key));
        for (const auto& e : v) {
          if (e.first.Scalar() == "name") c.name = name(e.first, e.second, key + ".name", map.delimiter);
          else c.unit = unit(e.first, e.second, key + ".unit", f);
        }
      } else {
        fail(kv.first, v, fmt::format("key '{}': expected a column name or {{name: ..., unit: ...}}, got {}",
                            key, text_of(v)));
      }
      map.columns.push_back(c);
    }
    // Every field's column (mapped, or its own name) is a different one.
    std::map<std::string, std::string> owner;  // column name -> field
    for (const FieldDef& f : kFields) {
      const MappedColumn* c = map.find(f.field);
      if (!c) owner.emplace(f.field, f.field);
    }
    for (const MappedColumn& c : map.columns) {
      const auto [it, fresh] = owner.emplace(c.name, c.field);
      if (fresh) continue;
      const MappedColumn* other = map.find(it->second);
      throw ConfigError(fmt::format(
          "{}: key 'columns.{}': value '{}' is also the column of field '{}' ({}): two fields "
          "cannot read one column", c.where, c.field, csv::printable(c.name), it->second,
          other ? "mapped at " + other->where
                : std::string("not mapped, it keeps its own name; map it to another name")));
    }
    return map;
  }

 private:
  std::string source_;
};

}  // namespace

const char* delimiter_name(CsvDelimiter d) {
  for (const auto& k : kDelimiters)
    if (k.delimiter == d) return k.name;
  return "?";
}

const MappedColumn* ColumnMap::find(const std::string& field) const {
  for (const MappedColumn& c : columns)
    if (c.field == field) return &c;
  return nullptr;
}

std::string ColumnMap::column_name(const std::string& field) const {
  const MappedColumn* c = find(field);
  return c ? c->name : field;
}

ColumnUnit ColumnMap::unit(const std::string& field) const {
  if (const MappedColumn* c = find(field)) return c->unit;
  const FieldDef* f = field_def(field);
  if (!f) throw std::out_of_range("not a flight-CSV field: " + field);
  return si_unit(*f);
}

nlohmann::ordered_json ColumnMap::to_json() const {
  nlohmann::ordered_json j;
  j["file"] = source;
  j["delimiter"] = delimiter_name(delimiter);
  nlohmann::ordered_json cols = nlohmann::ordered_json::object();
  for (const MappedColumn& c : columns) cols[c.field] = {{"name", c.name}, {"unit", c.unit.name}};
  j["columns"] = cols;
  return j;
}

std::vector<std::string> units_of_field(const std::string& field) {
  std::vector<std::string> out;
  if (const FieldDef* f = field_def(field)) {
    for (const UnitDef& u : f->quantity->units) out.emplace_back(u.name);
  }
  return out;
}

ColumnMap parse_column_map(const std::string& yaml_text, const std::string& source) {
  return Parser(source).parse(yaml_text);
}

ColumnMap read_column_map(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("{}: cannot open the column map", path));
  std::string text(kMaxMapBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw ConfigError(fmt::format("{}: read error", path));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxMapBytes) {
    throw ConfigError(fmt::format("{}: more than {} bytes: not a column map (a few hundred bytes "
                                  "of YAML)", path, kMaxMapBytes));
  }
  return parse_column_map(text, path);
}

}  // namespace obsloc
