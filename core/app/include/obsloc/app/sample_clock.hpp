// Sample times of a recording: k * dt when every utime lies on the trial.dt grid from the
// first sample (so that a replayed simulation's times are bit for bit the trial's), else
// microseconds / 1e6 from the first sample.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "obsloc/io/records.hpp"

namespace obsloc {

class SampleClock {
 public:
  SampleClock(const std::vector<std::int64_t>& utimes, std::int64_t utime0, double dt)
      : utime0_(utime0), dt_(dt) {
    on_grid_ = dt > 0.0;
    for (std::int64_t u : utimes) {
      if (!on_grid_) break;
      on_grid_ = step_utime(step(u), dt) == u - utime0;
    }
  }
  std::int64_t step(std::int64_t utime) const {
    return std::llround(static_cast<double>(utime - utime0_) / (dt_ * 1e6));
  }
  double time(std::int64_t utime) const {
    return on_grid_ ? static_cast<double>(step(utime)) * dt_
                    : static_cast<double>(utime - utime0_) / 1e6;
  }
  bool on_grid() const { return on_grid_; }

 private:
  std::int64_t utime0_;
  double dt_;
  bool on_grid_ = false;
};

}  // namespace obsloc
