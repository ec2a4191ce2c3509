// estimates.csv, replay's table of estimates for people and spreadsheets (docs/replay.md):
// one row per sample (a swarm: one row per sample and follower), the estimate, its
// covariance, the range fused there and its innovation, and, where the recording has ground
// truth, the truth, the error and the NEES.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "obsloc/estimation/measurement.hpp"
#include "obsloc/model/types.hpp"

namespace obsloc {

struct EstimateRow {
  double t = 0.0;           // s from the first sample (the metrics' times)
  std::int64_t utime = 0;   // the recording's own clock, us
  int follower = 1;         // swarm: follower k (1..M-1); the pair: 1 (robot j)
  State x = State::Zero();  // [x, y, psi]
  Covariance P = Covariance::Zero();
  int hypotheses = 1;
  std::optional<double> range;  // the range that arrived at this sample (m), as recorded
  MeasurementUpdate update;     // its fusion (used, gated, innovation, S, NIS)
  long other_ranges = 0;        // swarm: ranges between followers involving this one, fused here
  std::optional<State> truth;   // relative truth at this sample
  State error = State::Zero();  // x - truth, psi wrapped (with truth)
  std::optional<double> nees;   // error' P^-1 error (with truth)
};

// The columns of estimates.csv, in order (`swarm`: with `follower` and `other_ranges`; `truth`:
// with x_true .. nees).
std::vector<std::string> estimates_csv_columns(bool swarm, bool truth);

// Writes `rows` to `path` (whole or not at all: atomic_file.hpp) with a comment
// line naming `source`; numbers in the shortest form that reads back to the same double, empty
// cells for what a row lacks. The truth columns are written when any row has truth. Throws
// std::runtime_error naming the path.
void write_estimates_csv(const std::string& path, const std::vector<EstimateRow>& rows, bool swarm,
                         const std::string& source);

}  // namespace obsloc
