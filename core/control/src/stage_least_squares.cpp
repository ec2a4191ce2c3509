// Levenberg-Marquardt on a stage-structured least-squares problem: the residuals and their
// Jacobians block by block, J^T J assembled into a block-tridiagonal matrix, the damped
// step by block Cholesky; the trust-region loop and the projected Armijo line search as
// Ceres runs them for the NMPC (its defaults quoted where they are used).
#include "stage_least_squares.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "block_tridiagonal.hpp"

namespace obsloc {
namespace {

using Clock = std::chrono::steady_clock;
// A residual's Jacobian of one block, as Ceres writes it.
using RowMajorMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Ceres' Solver::Options defaults the NMPC leaves as they are.
constexpr double kFunctionTolerance = 1e-6;
constexpr double kGradientTolerance = 1e-10;
constexpr double kParameterTolerance = 1e-8;
constexpr double kMinRelativeDecrease = 1e-3;
constexpr double kMinTrustRegionRadius = 1e-32;
constexpr double kMaxTrustRegionRadius = 1e16;
constexpr double kMinLmDiagonal = 1e-6;
constexpr double kMaxLmDiagonal = 1e32;
constexpr int kMaxConsecutiveInvalidSteps = 5;
constexpr double kSufficientDecrease = 1e-4;  // Armijo
constexpr double kMaxStepContraction = 1e-3;
constexpr double kMinStepContraction = 0.6;
constexpr double kMinStepSize = 1e-9;

double polynomial_value(const double* c, int degree, double x) {
  double v = 0.0;
  for (int i = degree; i >= 0; --i) v = v * x + c[i];
  return v;
}

// The step in [lo, hi] minimizing the polynomial through f(0) = f0, f'(0) = g0, f(a) = fa
// and, if `three`, f(b) = fb (a quadratic, or a cubic): the better of the interval's middle,
// its ends and the stationary points inside it (the real parts of complex ones), as Ceres'
// MinimizeInterpolatingPolynomial.
double interpolated_step(double f0, double g0, double a, double fa, bool three, double b, double fb,
                         double lo, double hi) {
  double c[4] = {f0, g0, 0.0, 0.0};
  int degree = 2;
  if (!three) {
    c[2] = (fa - f0 - g0 * a) / (a * a);
  } else {
    degree = 3;
    // [a^3 a^2; b^3 b^2] [c3; c2] = [fa - f0 - g0 a; fb - f0 - g0 b]
    const double ra = fa - f0 - g0 * a, rb = fb - f0 - g0 * b;
    const double det = a * a * a * b * b - a * a * b * b * b;
    c[3] = (ra * b * b - rb * a * a) / det;
    c[2] = (a * a * a * rb - b * b * b * ra) / det;
  }
  double best_x = 0.5 * (lo + hi);
  double best = polynomial_value(c, degree, best_x);
  auto consider = [&](double x) {
    if (!(x >= lo && x <= hi)) return;
    const double v = polynomial_value(c, degree, x);
    if (v < best) {
      best = v;
      best_x = x;
    }
  };
  consider(lo);
  consider(hi);
  // f'(x) = c1 + 2 c2 x + 3 c3 x^2
  const double q2 = 3.0 * c[3], q1 = 2.0 * c[2], q0 = c[1];
  if (q2 != 0.0) {
    const double disc = q1 * q1 - 4.0 * q2 * q0;
    if (disc >= 0.0) {
      const double s = std::sqrt(disc);
      consider((-q1 + s) / (2.0 * q2));
      consider((-q1 - s) / (2.0 * q2));
    } else {
      consider(-q1 / (2.0 * q2));
    }
  } else if (q1 != 0.0) {
    consider(-q0 / q1);
  }
  return best_x;
}

}  // namespace

struct StageLeastSquares::Variable {
  double* values;
  int size, stage, offset;  // offset: its first entry in z (stage * stage size + within)
  double lower, upper;
};

struct StageLeastSquares::Residual {
  std::unique_ptr<ceres::CostFunction> cost;
  std::vector<int> variable;           // per parameter block: index into variables_, or -1
  std::vector<const double*> constant;  // per parameter block, where variable is -1
  int rows = 0, cols = 0;               // cols: the entries of its variable blocks
  int row_offset = 0, jacobian_offset = 0;
  int first_stage = -1;                 // of its variables (-1: none)
  bool couples = false;                 // it reads first_stage and the next one
};

// Everything a solve needs, sized once the layout is known.
class StageLeastSquares::Workspace {
 public:
  Workspace(int stages, int stage_size, int rows, int jacobian_entries)
      : normal(stages, stage_size), system(stages, stage_size) {
    const int n = stages * stage_size;
    z.setZero(n);
    candidate.setZero(n);
    trial.setZero(n);
    gradient.setZero(n);
    scale.setOnes(n);
    step.setZero(n);
    lower.setZero(n);
    upper.setZero(n);
    r.setZero(rows);
    r_trial.setZero(rows);
    model.setZero(rows);
    jacobians.assign(static_cast<std::size_t>(jacobian_entries), 0.0);
  }

  Eigen::VectorXd z, candidate, trial, gradient, scale, step, lower, upper;
  Eigen::VectorXd r, r_trial, model;  // residuals at z and at a trial point, J * step
  std::vector<double> jacobians;    // per residual, per variable block: rows x size, row-major
  BlockTridiagonal normal, system;  // J^T J at z; the damped, scaled copy factored
  bool bounded = false;             // any finite bound (Ceres then runs the line search)
  std::vector<const double*> params;
  std::vector<double*> jacobian_ptrs;
};

StageLeastSquares::StageLeastSquares(int stages) : stages_(stages) {
  if (stages < 1) throw std::invalid_argument("StageLeastSquares: at least one stage");
}

StageLeastSquares::~StageLeastSquares() = default;

void StageLeastSquares::add_variable(int stage, double* values, int size, double lower, double upper) {
  if (work_) throw std::logic_error("StageLeastSquares: variables added after a solve");
  if (stage < 0 || stage >= stages_ || size < 1 || values == nullptr || !(lower <= upper)) {
    throw std::invalid_argument("StageLeastSquares: a variable block out of the stages or empty");
  }
  if (!index_.emplace(values, static_cast<int>(variables_.size())).second) {
    throw std::invalid_argument("StageLeastSquares: a variable block added twice");
  }
  variables_.push_back(Variable{values, size, stage, -1, lower, upper});
}

void StageLeastSquares::add_residual(std::unique_ptr<ceres::CostFunction> cost,
                                     const std::vector<double*>& blocks) {
  if (work_) throw std::logic_error("StageLeastSquares: residuals added after a solve");
  const std::vector<int32_t>& sizes = cost->parameter_block_sizes();
  if (sizes.size() != blocks.size()) {
    throw std::invalid_argument("StageLeastSquares: a residual's blocks are not its cost's");
  }
  Residual res;
  int first = stages_, last = -1;
  for (std::size_t j = 0; j < blocks.size(); ++j) {
    const auto found = index_.find(blocks[j]);
    const int index = found == index_.end() ? -1 : found->second;
    if (index >= 0) {
      const Variable& var = variables_[static_cast<std::size_t>(index)];
      if (var.size != sizes[j]) throw std::invalid_argument("StageLeastSquares: a block of another size");
      first = std::min(first, var.stage);
      last = std::max(last, var.stage);
      res.cols += var.size;
    }
    res.variable.push_back(index);
    res.constant.push_back(index >= 0 ? nullptr : blocks[j]);
  }
  if (last - first > 1) {
    throw std::invalid_argument("StageLeastSquares: a residual reading stages " + std::to_string(first) +
                                " and " + std::to_string(last) + " (at most one apart)");
  }
  res.first_stage = last >= 0 ? first : -1;
  res.couples = last == first + 1;
  res.rows = cost->num_residuals();
  res.cost = std::move(cost);
  residuals_.push_back(std::move(res));
}

void StageLeastSquares::finish_layout() {
  std::vector<int> filled(static_cast<std::size_t>(stages_), 0);
  for (Variable& v : variables_) {
    v.offset = filled[static_cast<std::size_t>(v.stage)];
    filled[static_cast<std::size_t>(v.stage)] += v.size;
  }
  stage_size_ = filled.front();
  for (int f : filled) {
    if (f != stage_size_ || f == 0) {
      throw std::invalid_argument("StageLeastSquares: stages of different sizes (or empty)");
    }
  }
  for (Variable& v : variables_) v.offset += v.stage * stage_size_;
  int rows = 0, entries = 0;
  for (Residual& res : residuals_) {
    res.row_offset = rows;
    res.jacobian_offset = entries;
    rows += res.rows;
    entries += res.rows * res.cols;
  }
  work_ = std::make_unique<Workspace>(stages_, stage_size_, rows, entries);
  // The rows of a stage that residuals couple to the next stage: from the first such entry
  // on (the NMPC's: the positions, after the inputs).
  int first_coupled = stage_size_;
  for (const Residual& res : residuals_) {
    if (!res.couples) continue;
    for (int v : res.variable) {
      if (v < 0) continue;
      const Variable& var = variables_[static_cast<std::size_t>(v)];
      if (var.stage == res.first_stage) first_coupled = std::min(first_coupled, var.offset - var.stage * stage_size_);
    }
  }
  work_->normal.set_coupled_rows(stage_size_ - first_coupled);
  work_->system.set_coupled_rows(stage_size_ - first_coupled);
  for (const Variable& v : variables_) {
    work_->lower.segment(v.offset, v.size).setConstant(v.lower);
    work_->upper.segment(v.offset, v.size).setConstant(v.upper);
  }
  work_->bounded = (work_->lower.array() > -std::numeric_limits<double>::infinity()).any() ||
                   (work_->upper.array() < std::numeric_limits<double>::infinity()).any();
}

// The cost at z; with `jacobians` the residuals kept (r), J per block, the gradient J^T r and
// J^T J; without, the residuals in r_trial. False if a cost fails or is not finite.
bool StageLeastSquares::evaluate(const Eigen::VectorXd& z, double* cost, bool jacobians) {
  Workspace& w = *work_;
  const int n = stage_size_;
  if (jacobians) {
    w.gradient.setZero();
    w.normal.set_zero();
  }
  double sum = 0.0;
  for (Residual& res : residuals_) {
    const std::size_t blocks = res.variable.size();
    w.params.resize(blocks);
    w.jacobian_ptrs.resize(blocks);
    int column = 0;
    for (std::size_t j = 0; j < blocks; ++j) {
      const int v = res.variable[j];
      if (v >= 0) {
        const Variable& var = variables_[static_cast<std::size_t>(v)];
        w.params[j] = z.data() + var.offset;
        w.jacobian_ptrs[j] = w.jacobians.data() + res.jacobian_offset + res.rows * column;
        column += var.size;
      } else {
        w.params[j] = res.constant[j];
        w.jacobian_ptrs[j] = nullptr;
      }
    }
    double* r = (jacobians ? w.r : w.r_trial).data() + res.row_offset;
    if (!res.cost->Evaluate(w.params.data(), r, jacobians ? w.jacobian_ptrs.data() : nullptr)) return false;
    const Eigen::Map<const Eigen::VectorXd> rv(r, res.rows);
    sum += rv.squaredNorm();
    if (!jacobians || res.cols == 0) continue;
    // J^T r and the blocks of J^T J that the factorization reads (of a stage's own block
    // only the lower triangle, of the next stage's all), block pair by block pair.
    for (std::size_t a = 0; a < blocks; ++a) {
      if (res.variable[a] < 0) continue;
      const Variable& va = variables_[static_cast<std::size_t>(res.variable[a])];
      const RowMajorMap ja(w.jacobian_ptrs[a], res.rows, va.size);
      w.gradient.segment(va.offset, va.size).noalias() += ja.transpose().lazyProduct(rv);
      const int ra = va.offset - va.stage * n;
      for (std::size_t b = 0; b < blocks; ++b) {
        if (res.variable[b] < 0) continue;
        const Variable& vb = variables_[static_cast<std::size_t>(res.variable[b])];
        const int rb = vb.offset - vb.stage * n;
        Eigen::MatrixXd* target = nullptr;
        if (vb.stage == va.stage && ra >= rb) {
          target = &w.normal.diagonal(va.stage);
        } else if (vb.stage == va.stage + 1) {
          target = &w.normal.upper(va.stage);
        }
        if (target == nullptr) continue;
        if (va.size == 2 && vb.size == 2) {  // the NMPC's blocks: fixed width
          const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> a2(w.jacobian_ptrs[a], res.rows, 2);
          const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> b2(w.jacobian_ptrs[b], res.rows, 2);
          target->block<2, 2>(ra, rb).noalias() += a2.transpose().lazyProduct(b2);
        } else {
          const RowMajorMap jb(w.jacobian_ptrs[b], res.rows, vb.size);
          target->block(ra, rb, va.size, vb.size).noalias() += ja.transpose() * jb;
        }
      }
    }
  }
  *cost = 0.5 * sum;
  return std::isfinite(*cost);
}

double StageLeastSquares::cost() const {
  double sum = 0.0;
  std::vector<const double*> params;
  std::vector<double> r;
  for (const Residual& res : residuals_) {
    params.clear();
    for (std::size_t j = 0; j < res.variable.size(); ++j) {
      const int v = res.variable[j];
      params.push_back(v >= 0 ? variables_[static_cast<std::size_t>(v)].values : res.constant[j]);
    }
    r.assign(static_cast<std::size_t>(res.rows), 0.0);
    if (!res.cost->Evaluate(params.data(), r.data(), nullptr)) return std::numeric_limits<double>::quiet_NaN();
    for (double x : r) sum += x * x;
  }
  return sum;
}

NmpcSolveReport StageLeastSquares::solve(const NmpcParams& settings) {
  const auto start = Clock::now();
  NmpcSolveReport report;
  if (settings.line_search_interpolation != "quadratic" && settings.line_search_iterations > 0) {
    throw std::invalid_argument("StageLeastSquares: the line search interpolates quadratically only");
  }
  if (!work_) finish_layout();
  Workspace& w = *work_;
  const int n = stage_size_;
  auto project = [&](Eigen::VectorXd& x) { x = x.cwiseMax(w.lower).cwiseMin(w.upper); };
  auto elapsed = [&] { return ms_since(start); };
  // The values end at the last accepted point (the projected start if none was).
  auto write_back = [&] {
    for (const Variable& v : variables_) Eigen::Map<Eigen::VectorXd>(v.values, v.size) = w.z.segment(v.offset, v.size);
  };
  auto finish = [&](bool usable, const std::string& termination, double value) {
    write_back();
    report.solve_ms = elapsed();
    report.termination = termination;
    report.cost = 2.0 * value;
    report.ok = usable && std::isfinite(report.cost);
    if (usable && !report.ok) report.termination = "non-finite plan";
    return report;
  };

  // Iteration 0: the values, projected onto the bounds; cost, Jacobian, gradient there.
  for (const Variable& v : variables_) w.z.segment(v.offset, v.size) = Eigen::Map<const Eigen::VectorXd>(v.values, v.size);
  project(w.z);
  double current_cost = 0.0;
  auto t = Clock::now();
  const bool evaluated = evaluate(w.z, &current_cost, /*jacobians=*/true);
  report.jacobian_ms += ms_since(t);
  if (!evaluated) return finish(false, "FAILURE: residual and Jacobian evaluation failed", current_cost);
  // Jacobi scaling (Ceres' jacobi_scaling): 1 / (1 + |column of J|), fixed at iteration 0.
  for (int s = 0; s < stages_; ++s) {
    w.scale.segment(s * n, n) = (1.0 + w.normal.diagonal(s).diagonal().array().sqrt()).inverse().matrix();
  }
  auto gradient_converged = [&] {
    w.trial = w.z - w.gradient;
    project(w.trial);
    return (w.z - w.trial).lpNorm<Eigen::Infinity>() <= kGradientTolerance;
  };
  if (gradient_converged()) return finish(true, "CONVERGENCE", current_cost);

  double radius = settings.initial_trust_region_radius;
  double decrease_factor = 2.0;
  int invalid_steps = 0;
  std::string termination = "NO_CONVERGENCE";
  for (int iteration = 1;; ++iteration) {
    if (settings.max_solve_ms > 0.0 && elapsed() >= settings.max_solve_ms) break;
    if (iteration > settings.max_iterations) break;
    report.iterations = iteration;
    auto reject = [&] {
      radius /= decrease_factor;
      decrease_factor *= 2.0;
    };
    // The LM step in scaled variables y = z / scale: (S H S + diag(clamp(S H S)) / radius)
    // y = -S g, the step S y.
    t = Clock::now();
    for (int s = 0; s < stages_; ++s) {
      // Of D_s the lower triangle, of U_s the coupled rows: all the factorization reads.
      const auto sc = w.scale.segment(s * n, n);
      Eigen::MatrixXd& d = w.system.diagonal(s);
      d.triangularView<Eigen::Lower>() = sc.asDiagonal() * w.normal.diagonal(s) * sc.asDiagonal();
      d.diagonal() += d.diagonal().cwiseMax(kMinLmDiagonal).cwiseMin(kMaxLmDiagonal) / radius;
      if (s + 1 < stages_) {
        const int rows = w.system.coupled_rows();
        w.system.upper(s).bottomRows(rows) = sc.tail(rows).asDiagonal() * w.normal.upper(s).bottomRows(rows) *
                                          w.scale.segment((s + 1) * n, n).asDiagonal();
      }
    }
    bool valid = w.system.factorize();
    double model_change = 0.0;
    if (valid) {
      w.step = -w.scale.cwiseProduct(w.gradient);
      w.system.solve_in_place(w.step);
      w.step = w.scale.cwiseProduct(w.step);
      // Model residuals J * step; the model's decrease -(J step)^T (r + J step / 2).
      for (const Residual& res : residuals_) {
        auto m = w.model.segment(res.row_offset, res.rows);
        m.setZero();
        int column = 0;
        for (int v : res.variable) {
          if (v < 0) continue;
          const Variable& var = variables_[static_cast<std::size_t>(v)];
          const double* jv = w.jacobians.data() + res.jacobian_offset + res.rows * column;
          if (var.size == 2) {
            const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>> j2(jv, res.rows, 2);
            m.noalias() += j2.lazyProduct(w.step.segment<2>(var.offset));
          } else {
            m.noalias() += RowMajorMap(jv, res.rows, var.size) * w.step.segment(var.offset, var.size);
          }
          column += var.size;
        }
      }
      model_change = -w.model.dot(w.r + 0.5 * w.model);
      valid = model_change > 0.0 && w.step.allFinite();
    }
    report.linear_solver_ms += ms_since(t);
    if (!valid) {
      if (++invalid_steps >= kMaxConsecutiveInvalidSteps) {
        return finish(false, "FAILURE: consecutive invalid steps", current_cost);
      }
      reject();
      if (radius <= kMinTrustRegionRadius) {
        termination = "CONVERGENCE";
        break;
      }
      continue;
    }
    invalid_steps = 0;

    // The candidate: the projected step, shortened by the projected Armijo line search on a
    // bounded problem (Ceres' DoLineSearch), its cost reused.
    t = Clock::now();
    auto phi = [&](double alpha, double* value) {
      w.trial = w.z + alpha * w.step;
      project(w.trial);
      double c = 0.0;
      const bool ok = evaluate(w.trial, &c, false);
      *value = c;
      return ok && std::isfinite(c);
    };
    double candidate_cost = 0.0;
    bool candidate_valid = phi(1.0, &candidate_cost);
    w.candidate = w.trial;
    if (w.bounded && settings.line_search_iterations > 0) {
      const double g0 = w.gradient.dot(w.step);
      const double direction_norm = w.step.lpNorm<Eigen::Infinity>();
      double cur_x = 1.0, cur_value = candidate_cost;
      bool cur_valid = candidate_valid;
      double prev_x = 0.0, prev_value = 0.0;
      bool prev_valid = false;
      bool success = true;
      int searched = 0;
      while (!cur_valid || cur_value > current_cost + kSufficientDecrease * g0 * cur_x) {
        if (++searched >= settings.line_search_iterations) {
          success = false;
          break;
        }
        const double lo = kMaxStepContraction * cur_x, hi = kMinStepContraction * cur_x;
        const double next = !cur_valid ? std::min(std::max(0.5 * cur_x, lo), hi)
                                       : interpolated_step(current_cost, g0, cur_x, cur_value, prev_valid, prev_x,
                                                           prev_value, lo, hi);
        if (next * direction_norm < kMinStepSize) {
          success = false;
          break;
        }
        prev_x = cur_x;
        prev_value = cur_value;
        prev_valid = cur_valid;
        cur_x = next;
        cur_valid = phi(cur_x, &cur_value);
      }
      if (success && cur_x != 1.0) {
        w.candidate = w.trial;
        candidate_cost = cur_value;
        candidate_valid = cur_valid;
      }
    }
    report.residual_ms += ms_since(t);
    if (!candidate_valid) candidate_cost = std::numeric_limits<double>::max();

    // Ceres' convergence tests on the candidate, then the trust-region ratio.
    const double step_norm = (w.z - w.candidate).norm();
    if (step_norm <= kParameterTolerance * (w.z.norm() + kParameterTolerance)) {
      termination = "CONVERGENCE";
      break;
    }
    if (std::abs(current_cost - candidate_cost) <= kFunctionTolerance * current_cost) {
      termination = "CONVERGENCE";
      break;
    }
    const double rho = (current_cost - candidate_cost) / model_change;
    if (!(rho > kMinRelativeDecrease)) {
      reject();
      if (radius <= kMinTrustRegionRadius) {
        termination = "CONVERGENCE";
        break;
      }
      continue;
    }
    w.z.swap(w.candidate);
    current_cost = candidate_cost;
    radius = std::min(kMaxTrustRegionRadius, radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3)));
    decrease_factor = 2.0;
    // The next iteration's Jacobian (none after the last: Ceres evaluates it anyway).
    const bool last = iteration >= settings.max_iterations ||
                      (settings.max_solve_ms > 0.0 && elapsed() >= settings.max_solve_ms);
    if (last) break;
    t = Clock::now();
    const bool ok = evaluate(w.z, &current_cost, true);
    report.jacobian_ms += ms_since(t);
    if (!ok) return finish(false, "FAILURE: residual and Jacobian evaluation failed", current_cost);
    if (gradient_converged()) {
      termination = "CONVERGENCE";
      break;
    }
  }
  return finish(true, termination, current_cost);
}

}  // namespace obsloc
