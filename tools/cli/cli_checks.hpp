// CLI11 checks shared by the obsloc subcommands.
#pragma once

#include <cmath>
#include <string>

#include <CLI/CLI.hpp>

namespace obsloc::tools {

// CLI11's Range, PositiveNumber and NonNegativeNumber let "nan" through (every comparison
// with NaN is false): this rejects NaN and infinities. Combine: ->check(Finite)->check(...).
inline const CLI::Validator Finite(
    [](std::string& input) -> std::string {
      double v = 0.0;
      if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
      if (!std::isfinite(v)) return "'" + input + "' is not a finite number";
      return "";
    },
    "FINITE");

// CLI11's PositiveNumber and NonNegativeNumber print their range with DBL_MAX written out (a
// 300-digit number): these say the bound only. Numbers only; combine with Finite.
inline const CLI::Validator Positive(
    [](std::string& input) -> std::string {
      double v = 0.0;
      if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
      return v > 0.0 ? "" : "value " + input + " must be > 0";
    },
    "POSITIVE");
inline const CLI::Validator NonNegative(
    [](std::string& input) -> std::string {
      double v = 0.0;
      if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
      return v >= 0.0 ? "" : "value " + input + " must be >= 0";
    },
    "NONNEGATIVE");

}  // namespace obsloc::tools
