// Convergence time and post-convergence RMSE.
#include "obsloc/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace obsloc {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

TrialMetrics compute_metrics(const std::vector<double>& times,
                             const std::vector<Eigen::Vector3d>& errors,
                             const MetricsParams& params) {
  if (times.size() != errors.size()) throw std::invalid_argument("metrics: size mismatch");
  TrialMetrics m;
  if (times.empty()) {
    for (auto& a : m.axis) a.rmse_last = std::nan("");
    return m;
  }
  const double t_end = times.back();
  const double thresholds[3] = {params.position_threshold, params.position_threshold,
                                params.yaw_threshold};
  for (int a = 0; a < 3; ++a) {
    // The last sample above the threshold.
    std::ptrdiff_t last_above = -1;
    for (std::size_t k = times.size(); k-- > 0;) {
      if (!(std::abs(errors[k][a]) <= thresholds[a])) {  // NaN counts as above
        last_above = static_cast<std::ptrdiff_t>(k);
        break;
      }
    }
    if (last_above < 0) {
      m.axis[a].t_conv = times.front();
    } else if (static_cast<std::size_t>(last_above) + 1 < times.size()) {
      m.axis[a].t_conv = times[static_cast<std::size_t>(last_above) + 1];
    }
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < times.size(); ++k) {
      if (times[k] > t_end - params.last_window) {
        sum += errors[k][a] * errors[k][a];
        ++n;
      }
    }
    m.axis[a].rmse_last = n > 0 ? std::sqrt(sum / static_cast<double>(n)) : std::nan("");
  }
  return m;
}

}  // namespace obsloc
