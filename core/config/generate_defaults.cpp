// Build-time generator: core/config/default.yaml -> obsloc/config/defaults.hpp, one constexpr
// per key (obsloc::defaults::<section>::<key>), which the parameter structs' initialisers use:
// default.yaml is the only place a default is written.
//   generate_defaults DEFAULT_YAML OUT_HEADER
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace {

bool is_bool(const YAML::Node& n) {
  bool v;
  return YAML::convert<bool>::decode(n, v);
}

bool is_integer(const YAML::Node& n) {
  // [+-]?[0-9]+ (std::regex here trips GCC 12's -Wmaybe-uninitialized in sanitizer builds)
  const std::string& s = n.Scalar();
  const std::size_t start = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0;
  if (s.size() == start) return false;
  for (std::size_t i = start; i < s.size(); ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}

bool is_number(const YAML::Node& n) {
  double v;
  return YAML::convert<double>::decode(n, v);
}

// A double as a C++ literal that reads back to exactly the value yaml-cpp parses.
std::string double_literal(const YAML::Node& n) {
  std::string s = fmt::format("{}", n.as<double>());
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

std::string string_literal(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string constant(const std::string& key, const YAML::Node& n, const std::string& where) {
  if (n.IsSequence()) {
    std::string items;
    for (const auto& item : n) {
      if (!item.IsScalar() || !is_number(item)) throw std::runtime_error(where + ": a list of numbers expected");
      items += (items.empty() ? "" : ", ") + double_literal(item);
    }
    return fmt::format("inline constexpr std::array<double, {}> {}{{{}}};", n.size(), key, items);
  }
  if (!n.IsScalar()) throw std::runtime_error(where + ": a scalar or a list expected");
  // The same order as read_config's kinds: a boolean, then a number, else a string.
  if (is_bool(n)) return fmt::format("inline constexpr bool {} = {};", key, n.as<bool>() ? "true" : "false");
  if (is_number(n)) {
    if (is_integer(n)) return fmt::format("inline constexpr int {} = {};", key, n.as<int>());
    return fmt::format("inline constexpr double {} = {};", key, double_literal(n));
  }
  return fmt::format("inline constexpr char {}[] = {};", key, string_literal(n.Scalar()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: generate_defaults DEFAULT_YAML OUT_HEADER\n";
    return 2;
  }
  try {
    const YAML::Node root = YAML::LoadFile(argv[1]);
    std::ostringstream out;
    out << "// Generated from core/config/default.yaml by core/config/generate_defaults.cpp: do not\n"
           "// edit. Every default of obsloc::defaults::<section>::<key> is that key's value there.\n"
           "#pragma once\n\n#include <array>\n\nnamespace obsloc::defaults {\n";
    for (const auto& section : root) {
      const std::string name = section.first.as<std::string>();
      if (!section.second.IsMap()) throw std::runtime_error(name + ": a section expected");
      out << "\nnamespace " << name << " {\n";
      for (const auto& kv : section.second) {
        const std::string key = kv.first.as<std::string>();
        out << constant(key, kv.second, name + "." + key) << "\n";
      }
      out << "}  // namespace " << name << "\n";
    }
    out << "\n}  // namespace obsloc::defaults\n";
    // Rewrite only on change, so that editing a comment in default.yaml rebuilds nothing.
    std::string old;
    if (std::ifstream in(argv[2]); in) {
      std::stringstream b;
      b << in.rdbuf();
      old = b.str();
    }
    if (old != out.str()) std::ofstream(argv[2], std::ios::binary) << out.str();
  } catch (const std::exception& e) {
    std::cerr << argv[1] << ": " << e.what() << "\n";
    return 1;
  }
  return 0;
}
