// The stagewise least-squares solver (core/control/src: block_tridiagonal, stage_least_squares):
// the block Cholesky against a dense one, and the Levenberg-Marquardt iteration against
// ceres::Solve with the NMPC's options on a bounded chain problem.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <ceres/ceres.h>
#include <Eigen/Cholesky>

#include "block_tridiagonal.hpp"
#include "nmpc_ceres.hpp"
#include "obsloc/model/rng.hpp"
#include "stage_least_squares.hpp"

namespace obsloc {
namespace {

// Sizes dynamic (1, 3) and fixed (10, 18); couplings full, or from a block's last t rows on
// (set_coupled_rows: t = 4, and 0 for blocks that do not couple).
TEST(BlockTridiagonal, SolvesAsTheDenseCholesky) {
  Rng rng(3);
  struct Case {
    int n, coupled;
  };
  for (const Case& cs : {Case{1, 1}, Case{3, 3}, Case{10, 10}, Case{18, 18}, Case{10, 4}, Case{18, 4}, Case{10, 0}}) {
    const int n = cs.n, blocks = 7;
    // H = J^T J + I of a J whose rows read two consecutive blocks (of the first, only its
    // last `coupled` entries) or one: block tridiagonal, SPD.
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(3 * blocks * n, blocks * n);
    for (int s = 0; s < blocks; ++s) {
      for (int r = 0; r < 3 * n; ++r) {
        const bool coupling = r < 2 * n && s + 1 < blocks;
        for (int c = 0; c < 2 * n; ++c) {
          const bool own = c < n && (!coupling || c >= n - cs.coupled);
          const bool next = c >= n && coupling && cs.coupled > 0;
          if (own || next) j(3 * s * n + r, s * n + c) = rng.uniform(-1.0, 1.0);
        }
      }
    }
    const Eigen::MatrixXd h = j.transpose() * j + Eigen::MatrixXd::Identity(blocks * n, blocks * n);
    BlockTridiagonal bt(blocks, n);
    bt.set_coupled_rows(cs.coupled);
    for (int s = 0; s < blocks; ++s) {
      bt.diagonal(s) = h.block(s * n, s * n, n, n);
      if (s + 1 < blocks) bt.upper(s) = h.block(s * n, (s + 1) * n, n, n);
    }
    // H has no entries outside the three block diagonals.
    for (int s = 0; s + 2 < blocks; ++s) ASSERT_EQ(h.block(s * n, (s + 2) * n, n, n).norm(), 0.0);
    Eigen::VectorXd b(blocks * n);
    for (int i = 0; i < b.size(); ++i) b[i] = rng.uniform(-1.0, 1.0);
    const Eigen::VectorXd expected = h.llt().solve(b);
    ASSERT_TRUE(bt.factorize());
    Eigen::VectorXd x = b;
    bt.solve_in_place(x);
    EXPECT_LT((x - expected).norm(), 1e-10 * expected.norm()) << "n = " << n << ", coupled " << cs.coupled;
  }
}

TEST(BlockTridiagonal, RefusesAMatrixThatIsNotPositiveDefinite) {
  BlockTridiagonal bt(3, 2);
  for (int s = 0; s < 3; ++s) bt.diagonal(s) = Eigen::Matrix2d::Identity();
  bt.upper(1) = 2.0 * Eigen::Matrix2d::Identity();  // [I 2I; 2I I] has eigenvalue -1
  EXPECT_FALSE(bt.factorize());
  EXPECT_THROW(BlockTridiagonal(0, 2), std::invalid_argument);
}

// A chain of stages: x_{k+1} = x_k + h (sin(x_k[0]) u_k, cos(x_k[1]) u_k) + gap (the
// residual), u_k bounded, a target on every x and a smoothing of u: as the NMPC, each
// residual reads stage k - 1's x_k, stage k's u_k and x_{k+1}.
struct ChainStep final : ceres::SizedCostFunction<2, 2, 1, 2> {
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    const double* x = p[0];
    const double u = p[1][0];
    const double* next = p[2];
    constexpr double h = 0.3, w = 10.0;
    r[0] = w * (next[0] - x[0] - h * std::sin(x[0]) * u);
    r[1] = w * (next[1] - x[1] - h * std::cos(x[1]) * u);
    if (jac == nullptr) return true;
    if (jac[0] != nullptr) {
      jac[0][0] = -w * (1.0 + h * std::cos(x[0]) * u);
      jac[0][1] = 0.0;
      jac[0][2] = 0.0;
      jac[0][3] = -w * (1.0 - h * std::sin(x[1]) * u);
    }
    if (jac[1] != nullptr) {
      jac[1][0] = -w * h * std::sin(x[0]);
      jac[1][1] = -w * h * std::cos(x[1]);
    }
    if (jac[2] != nullptr) {
      jac[2][0] = w;
      jac[2][1] = 0.0;
      jac[2][2] = 0.0;
      jac[2][3] = w;
    }
    return true;
  }
};

struct Target final : ceres::SizedCostFunction<3, 2> {
  explicit Target(double a) : a_(a) {}
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    r[0] = p[0][0] - a_;
    r[1] = p[0][1] + 0.5 * a_;
    r[2] = 0.3 * p[0][0] * p[0][1];  // nonlinear
    if (jac != nullptr && jac[0] != nullptr) {
      jac[0][0] = 1.0;
      jac[0][1] = 0.0;
      jac[0][2] = 0.0;
      jac[0][3] = 1.0;
      jac[0][4] = 0.3 * p[0][1];
      jac[0][5] = 0.3 * p[0][0];
    }
    return true;
  }
  double a_;
};

struct Smooth final : ceres::SizedCostFunction<1, 1, 1> {
  bool Evaluate(double const* const* p, double* r, double** jac) const override {
    r[0] = 0.5 * (p[1][0] - p[0][0]);
    if (jac != nullptr) {
      if (jac[0] != nullptr) jac[0][0] = -0.5;
      if (jac[1] != nullptr) jac[1][0] = 0.5;
    }
    return true;
  }
};

struct Chain {
  static constexpr int kStages = 12;
  std::vector<Eigen::Vector2d> x;  // x_0 (constant) .. x_N
  std::vector<double> u;
  Chain() : x(kStages + 1), u(kStages) {
    x[0] << 0.7, -0.4;
    for (int k = 1; k <= kStages; ++k) x[static_cast<std::size_t>(k)] << 0.1 * k, 0.2 - 0.05 * k;
    for (int k = 0; k < kStages; ++k) u[static_cast<std::size_t>(k)] = 0.3 * std::sin(k);
  }
  template <typename Add>
  void residuals(Add add) {
    for (int k = 0; k < kStages; ++k) {
      const auto i = static_cast<std::size_t>(k);
      add(new ChainStep, std::vector<double*>{x[i].data(), &u[i], x[i + 1].data()});
      add(new Target(1.5 + 0.1 * k), std::vector<double*>{x[i + 1].data()});
      if (k > 0) add(new Smooth, std::vector<double*>{&u[i - 1], &u[i]});
    }
  }
};

constexpr double kUMin = -0.25, kUMax = 0.25;  // active: the unconstrained optimum flies faster

void solve_with_ceres(Chain& c, const NmpcParams& settings) {
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  for (auto& x : c.x) problem.AddParameterBlock(x.data(), 2);
  problem.SetParameterBlockConstant(c.x[0].data());
  for (double& u : c.u) {
    problem.AddParameterBlock(&u, 1);
    problem.SetParameterLowerBound(&u, 0, kUMin);
    problem.SetParameterUpperBound(&u, 0, kUMax);
  }
  c.residuals([&](ceres::CostFunction* f, const std::vector<double*>& b) { problem.AddResidualBlock(f, nullptr, b); });
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (int k = 1; k <= Chain::kStages; ++k) ordering->AddElementToGroup(c.x[static_cast<std::size_t>(k)].data(), 0);
  for (double& u : c.u) ordering->AddElementToGroup(&u, 0);
  const NmpcSolveReport r = solve_nmpc_problem(problem, ordering, settings);
  ASSERT_TRUE(r.ok) << r.termination;
}

// The chain as a StageLeastSquares: stage k = u_k and x_{k+1}.
void add_chain(StageLeastSquares& problem, Chain& c) {
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < Chain::kStages; ++k) {
    problem.add_variable(k, &c.u[static_cast<std::size_t>(k)], 1, kUMin, kUMax);
    problem.add_variable(k, c.x[static_cast<std::size_t>(k + 1)].data(), 2, -inf, inf);
  }
  c.residuals([&](ceres::CostFunction* f, const std::vector<double*>& b) {
    problem.add_residual(std::unique_ptr<ceres::CostFunction>(f), b);
  });
}

NmpcSolveReport solve_stagewise(Chain& c, const NmpcParams& settings) {
  StageLeastSquares problem(Chain::kStages);
  add_chain(problem, c);
  return problem.solve(settings);
}

TEST(StageLeastSquares, TakesCeresLevenbergMarquardtSteps) {
  for (int iterations : {1, 2, 3, 8, 50}) {
    for (int line_search : {0, 4}) {
      for (double radius : {1e4, 1.0}) {
        NmpcParams settings;
        settings.max_iterations = iterations;
        settings.line_search_iterations = line_search;
        settings.initial_trust_region_radius = radius;
        Chain a, b;
        solve_with_ceres(a, settings);
        const NmpcSolveReport r = solve_stagewise(b, settings);
        ASSERT_TRUE(r.ok) << r.termination;
        double worst = 0.0;
        for (std::size_t k = 0; k < a.u.size(); ++k) {
          worst = std::max({worst, std::abs(a.u[k] - b.u[k]), (a.x[k + 1] - b.x[k + 1]).norm()});
        }
        EXPECT_LT(worst, 1e-9) << iterations << " iterations, line search " << line_search << ", radius " << radius;
        bool at_bound = false;
        for (double u : b.u) at_bound = at_bound || u == kUMax || u == kUMin;
        if (iterations >= 8) {
          EXPECT_TRUE(at_bound) << "8e active";
        }
        EXPECT_EQ(b.x[0], Eigen::Vector2d(0.7, -0.4)) << "x_0 is a constant";
      }
    }
  }
}

TEST(StageLeastSquares, ConvergedSolveLowersTheCostAndReportsIt) {
  NmpcParams settings;
  settings.max_iterations = 100;
  Chain c;
  StageLeastSquares problem(Chain::kStages);
  add_chain(problem, c);
  const double before = problem.cost();
  const NmpcSolveReport r = problem.solve(settings);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.termination, "CONVERGENCE");
  EXPECT_LT(r.iterations, 100);
  EXPECT_LT(r.cost, 0.5 * before);
  EXPECT_NEAR(problem.cost(), r.cost, 1e-12 * r.cost) << "the solution written back";
  for (double u : c.u) {
    EXPECT_GE(u, kUMin);
    EXPECT_LE(u, kUMax);
  }
}

TEST(StageLeastSquares, RefusesAResidualAcrossStagesAndUnequalStages) {
  std::vector<double> a(2), b(2), c(2), d(1);
  StageLeastSquares problem(3);
  problem.add_variable(0, a.data(), 2, -1, 1);
  problem.add_variable(1, b.data(), 2, -1, 1);
  problem.add_variable(2, c.data(), 2, -1, 1);
  EXPECT_THROW(problem.add_variable(1, b.data(), 2, -1, 1), std::invalid_argument);
  EXPECT_THROW(problem.add_residual(std::make_unique<Smooth>(), {a.data(), c.data()}), std::invalid_argument);
  EXPECT_THROW(problem.add_residual(std::make_unique<Target>(0.0), {d.data(), a.data()}), std::invalid_argument);
  StageLeastSquares uneven(2);
  uneven.add_variable(0, a.data(), 2, -1, 1);
  uneven.add_variable(1, d.data(), 1, -1, 1);
  uneven.add_residual(std::make_unique<Target>(0.0), {a.data()});
  EXPECT_THROW(uneven.solve(NmpcParams()), std::invalid_argument);
}

}  // namespace
}  // namespace obsloc
