// Writing estimates.csv.
#include "obsloc/io/estimates_csv.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "obsloc/io/atomic_file.hpp"

namespace obsloc {
namespace {

void number(std::string& row, double v) {
  row += ',';
  fmt::format_to(std::back_inserter(row), "{}", v);  // shortest round trip
}

}  // namespace

std::vector<std::string> estimates_csv_columns(bool swarm, bool truth) {
  std::vector<std::string> c = {"t", "utime"};
  if (swarm) c.push_back("follower");
  for (const char* n : {"x", "y", "psi", "P_xx", "P_xy", "P_xpsi", "P_yy", "P_ypsi", "P_psipsi",
                        "hypotheses", "range", "range_used", "range_gated", "innovation",
                        "innovation_var", "nis"}) {
    c.emplace_back(n);
  }
  if (swarm) c.emplace_back("other_ranges");
  if (truth) {
    for (const char* n : {"x_true", "y_true", "psi_true", "err_x", "err_y", "err_psi", "nees"}) {
      c.emplace_back(n);
    }
  }
  return c;
}

void write_estimates_csv(const std::string& path, const std::vector<EstimateRow>& rows, bool swarm,
                         const std::string& source) {
  const bool truth = std::any_of(rows.begin(), rows.end(), [](const EstimateRow& r) { return r.truth.has_value(); });
  std::string text = fmt::format("# obsloc replay estimates (docs/replay.md); from {}\n", source);
  const auto cols = estimates_csv_columns(swarm, truth);
  for (std::size_t k = 0; k < cols.size(); ++k) text += (k ? "," : "") + cols[k];
  text += '\n';
  std::string row;
  write_file_atomically(path, [&](std::ostream& out) {
  for (const EstimateRow& r : rows) {
    row.clear();
    fmt::format_to(std::back_inserter(row), "{},{}", r.t, r.utime);
    if (swarm) fmt::format_to(std::back_inserter(row), ",{}", r.follower);
    for (int k = 0; k < 3; ++k) number(row, r.x[k]);
    for (const auto& [a, b] : {std::pair{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}}) number(row, r.P(a, b));
    fmt::format_to(std::back_inserter(row), ",{}", r.hypotheses);
    if (r.range) {
      number(row, *r.range);
      fmt::format_to(std::back_inserter(row), ",{},{}", r.update.used ? 1 : 0, r.update.gated ? 1 : 0);
      if (r.update.used || r.update.gated) {
        number(row, r.update.innovation);
        number(row, r.update.innovation_variance);
        number(row, r.update.nis);
      } else {
        row += ",,,";
      }
    } else {
      row += ",,0,0,,,";
    }
    if (swarm) fmt::format_to(std::back_inserter(row), ",{}", r.other_ranges);
    if (truth) {
      if (r.truth) {
        for (int k = 0; k < 3; ++k) number(row, (*r.truth)[k]);
        for (int k = 0; k < 3; ++k) number(row, r.error[k]);
        if (r.nees) {
          number(row, *r.nees);
        } else {
          row += ',';
        }
      } else {
        row += ",,,,,,,";
      }
    }
    row += '\n';
    text += row;
    if (text.size() > (1u << 20)) {  // written in pieces of about 1 MB
      out << text;
      text.clear();
    }
  }
  out << text;
  });
}

}  // namespace obsloc
