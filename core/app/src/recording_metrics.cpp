// The long-recording figures of a replay's estimates.
#include "obsloc/app/recording_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "obsloc/model/angles.hpp"

namespace obsloc {
namespace {


ConsistencySummary summarize(std::vector<double> v, const ChiSquareBand& band) {
  ConsistencySummary s;
  s.samples = static_cast<long>(v.size());
  if (v.empty()) return s;
  double sum = 0.0;
  long inside = 0;
  for (double x : v) {
    sum += x;
    inside += (x >= band.lower && x <= band.upper) ? 1 : 0;
  }
  s.mean = sum / static_cast<double>(v.size());
  s.median = percentile(std::move(v), 0.5);
  s.inside_95 = static_cast<double>(inside) / static_cast<double>(s.samples);
  return s;
}

AxisRmse rmse(const std::vector<const EstimateRow*>& rows) {
  AxisRmse r;
  double sq[3] = {0.0, 0.0, 0.0};
  for (const EstimateRow* row : rows) {
    for (int k = 0; k < 3; ++k) sq[k] += row->error[k] * row->error[k];
  }
  r.samples = static_cast<long>(rows.size());
  if (rows.empty()) return r;
  const double n = static_cast<double>(rows.size());
  r.x = std::sqrt(sq[0] / n);
  r.y = std::sqrt(sq[1] / n);
  r.psi = std::sqrt(sq[2] / n);
  r.position = std::sqrt((sq[0] + sq[1]) / n);
  return r;
}

nlohmann::ordered_json opt(const std::optional<double>& v) {
  return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json to_json(const AxisRmse& r) {
  return {{"x", r.x}, {"y", r.y}, {"psi", r.psi}, {"position", r.position}, {"samples", r.samples}};
}

nlohmann::ordered_json to_json(const ConsistencySummary& s) {
  nlohmann::ordered_json j;
  j["mean"] = s.samples ? nlohmann::ordered_json(s.mean) : nlohmann::ordered_json(nullptr);
  j["median"] = s.samples ? nlohmann::ordered_json(s.median) : nlohmann::ordered_json(nullptr);
  j["inside_95"] = s.samples ? nlohmann::ordered_json(s.inside_95) : nlohmann::ordered_json(nullptr);
  j["samples"] = s.samples;
  return j;
}

nlohmann::ordered_json to_json(const ChiSquareBand& b) {
  return {{"dof", b.dof}, {"lower", b.lower}, {"upper", b.upper}};
}

}  // namespace

void set_truth(EstimateRow& row, const State& truth) {
  row.truth = truth;
  row.error = row.x - truth;
  row.error[2] = wrap_angle(row.error[2]);
  const Eigen::LDLT<Covariance> ldlt(row.P);
  if (ldlt.info() == Eigen::Success && (ldlt.vectorD().array() > 0.0).all()) {
    row.nees = row.error.dot(ldlt.solve(row.error));
  } else {
    row.nees.reset();
  }
}

double chi_square_cdf(double x, int dof) {
  if (dof != 1 && dof != 3) throw std::invalid_argument("chi_square_cdf: dof must be 1 or 3");
  if (!(x > 0.0)) return 0.0;
  const double e = std::erf(std::sqrt(x / 2.0));
  if (dof == 1) return e;
  return e - std::sqrt(2.0 * x / kPi) * std::exp(-x / 2.0);
}

double chi_square_quantile(double p, int dof) {
  if (dof != 1 && dof != 3) throw std::invalid_argument("chi_square_quantile: dof must be 1 or 3");
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("chi_square_quantile: p must be in (0, 1)");
  double lo = 0.0, hi = 1.0;
  while (chi_square_cdf(hi, dof) < p) hi *= 2.0;
  while (hi - lo > 1e-12 * hi) {
    const double mid = 0.5 * (lo + hi);
    if (chi_square_cdf(mid, dof) < p) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

ChiSquareBand chi_square_band_95(int dof) {
  return ChiSquareBand{dof, chi_square_quantile(0.025, dof), chi_square_quantile(0.975, dof)};
}

RecordingMetrics recording_metrics(const std::vector<EstimateRow>& rows, const MetricsParams& params) {
  RecordingMetrics m;
  m.nis_band = chi_square_band_95(1);
  m.nees_band = chi_square_band_95(3);
  m.rows = static_cast<long>(rows.size());
  if (rows.empty()) return m;
  m.duration_s = rows.back().t - rows.front().t;

  std::vector<double> nis;
  std::int64_t last_range = rows.front().utime;
  std::int64_t gap = 0;
  for (const EstimateRow& r : rows) {
    if (!r.range) continue;
    ++m.ranges;
    gap = std::max(gap, r.utime - last_range);
    last_range = r.utime;
    if (r.update.used || r.update.gated) nis.push_back(r.update.nis);
  }
  gap = std::max(gap, rows.back().utime - last_range);
  m.longest_range_gap_s = static_cast<double>(gap) * 1e-6;
  m.nis = summarize(std::move(nis), m.nis_band);

  std::vector<const EstimateRow*> with_truth;
  for (const EstimateRow& r : rows)
    if (r.truth) with_truth.push_back(&r);
  if (with_truth.empty()) return m;
  m.truth = true;
  m.truth_samples = static_cast<long>(with_truth.size());
  auto inside = [&](const EstimateRow& r) {
    return std::abs(r.error[0]) <= params.position_threshold &&
           std::abs(r.error[1]) <= params.position_threshold &&
           std::abs(r.error[2]) <= params.yaw_threshold;
  };
  // Lock-on: the first run of inside rows spanning kLockOnWindowS.
  std::optional<double> run_start;
  for (const EstimateRow* r : with_truth) {
    if (!inside(*r)) {
      run_start.reset();
      continue;
    }
    if (!run_start) run_start = r->t;
    if (r->t - *run_start >= kLockOnWindowS - 1e-9) {
      m.lock_on_s = run_start;
      break;
    }
  }
  m.rmse_all = rmse(with_truth);
  std::vector<double> nees;
  for (const EstimateRow* r : with_truth)
    if (r->nees) nees.push_back(*r->nees);
  m.nees_all = summarize(std::move(nees), m.nees_band);
  if (!m.lock_on_s) return m;

  const double t_lock = *m.lock_on_s;
  std::vector<const EstimateRow*> after;
  std::vector<double> nees_after;
  double in_time = 0.0, all_time = 0.0;
  const EstimateRow* prev = nullptr;
  for (const EstimateRow* r : with_truth) {
    if (r->t >= t_lock) {
      after.push_back(r);
      if (r->nees) nees_after.push_back(*r->nees);
      if (prev != nullptr && r->t > t_lock) {
        const double w = r->t - prev->t;
        all_time += w;
        if (inside(*r)) in_time += w;
      }
    }
    prev = r;
  }
  m.inside_after_lock_on = all_time > 0.0 ? in_time / all_time : 1.0;
  m.rmse_after_lock_on = rmse(after);
  m.nees_after_lock_on = summarize(std::move(nees_after), m.nees_band);
  return m;
}

nlohmann::ordered_json to_json(const RecordingMetrics& m) {
  nlohmann::ordered_json j;
  j["duration_s"] = m.duration_s;
  j["samples"] = m.rows;
  j["ranges"] = m.ranges;
  j["longest_range_gap_s"] = m.longest_range_gap_s;
  j["nis"] = to_json(m.nis);
  j["nis"]["band_95"] = to_json(m.nis_band);
  if (!m.truth) return j;
  j["truth_samples"] = m.truth_samples;
  j["lock_on_window_s"] = kLockOnWindowS;
  j["lock_on_s"] = opt(m.lock_on_s);
  j["inside_after_lock_on"] = opt(m.inside_after_lock_on);
  j["rmse"] = {{"all", to_json(m.rmse_all)},
               {"after_lock_on", m.rmse_after_lock_on ? to_json(*m.rmse_after_lock_on)
                                                      : nlohmann::ordered_json(nullptr)}};
  j["nees"] = {{"band_95", to_json(m.nees_band)},
               {"all", to_json(m.nees_all)},
               {"after_lock_on", m.nees_after_lock_on ? to_json(*m.nees_after_lock_on)
                                                      : nlohmann::ordered_json(nullptr)}};
  return j;
}

}  // namespace obsloc
