// Localization metrics of one trial (paper section 4.2): convergence time per axis and the
// post-convergence RMSE over the last seconds.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "obsloc/config/defaults.hpp"

namespace obsloc {

// The `metrics:` section of default.yaml.
struct MetricsParams {
  double position_threshold = defaults::metrics::position_threshold;  // m, |error| on x and on y
  double yaw_threshold = defaults::metrics::yaw_threshold;  // rad, |wrapped error| on psi
  // s, post-convergence window at the trial's end
  double last_window = defaults::metrics::last_window;
};

struct AxisMetrics {
  // Convergence time: the time of the first sample after the last one whose absolute
  // error is above the threshold (0 if none is). Empty if the final sample is above it:
  // the trial never converged on that axis.
  std::optional<double> t_conv;
  double rmse_last = 0.0;  // RMSE over the samples with t > t_end - last_window
};

struct TrialMetrics {
  std::array<AxisMetrics, 3> axis;  // x, y, psi
  bool converged_all() const {
    return axis[0].t_conv && axis[1].t_conv && axis[2].t_conv;
  }
};

// The q-quantile (0..1) of v with linear interpolation between order statistics; 0 for an
// empty v. Used for solve-time and convergence-time summaries.
double percentile(std::vector<double> v, double q);

// times: sample times (s), increasing; errors: estimate - truth per sample, yaw already
// wrapped to [-pi, pi).
TrialMetrics compute_metrics(const std::vector<double>& times,
                             const std::vector<Eigen::Vector3d>& errors,
                             const MetricsParams& params);

}  // namespace obsloc
