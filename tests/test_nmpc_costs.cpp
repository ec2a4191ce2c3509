// The NMPC's residuals (core/control/src/nmpc_costs.hpp) and its problem description
// (nmpc_problem.hpp): white-box tests of control's private headers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <ceres/gradient_checker.h>

#include "nmpc_costs.hpp"
#include "nmpc_problem.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/rng.hpp"

namespace obsloc {
namespace {

// The analytic Jacobians of `f` against Ceres' numeric differentiation at `params`, block by
// block. GradientChecker differentiates with Ridders' method, whose first steps are 32 times
// `step` (relative, and at least `step`): Ceres' default 1e-2 would step across the hinges'
// kinks, so the steps here stay well inside the side of the kink each point is on.
void expect_jacobians_match(const ceres::CostFunction& f, std::vector<std::vector<double>> params,
                            const std::string& what, double step = 1e-6) {
  const std::vector<const ceres::Manifold*> euclidean(params.size(), nullptr);
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = step;
  const ceres::GradientChecker checker(&f, &euclidean, options);
  std::vector<const double*> blocks;
  for (const auto& p : params) blocks.push_back(p.data());
  if (checker.Probe(blocks.data(), 1e-5, nullptr)) return;
  // The details only on failure: ProbeResults' matrices are allocated inside libceres, and
  // under ASan Eigen in this file frees with its own aligned allocator (it trusts glibc's
  // malloc alignment only without ASan), so they are left unfreed rather than freed wrongly.
  auto* results = new ceres::GradientChecker::ProbeResults;
  checker.Probe(blocks.data(), 1e-5, results);
  ADD_FAILURE() << what << ": largest relative error " << results->maximum_relative_error
                << "\n" << results->error_log;
}

// The step data of a horizon of n stages with every stage's box [lo, hi]^2.
NmpcStepData step_data(double psi, int n, double lo, double hi) {
  NmpcStepData d;
  d.R = Rotation2d(psi);
  d.sqrt_w_C = std::sqrt(2.0);
  d.reference.assign(static_cast<std::size_t>(n + 1), Eigen::Vector2d(1.0, 1.0));
  d.p_lower.assign(static_cast<std::size_t>(n + 1), Eigen::Vector2d::Constant(lo));
  d.p_upper.assign(static_cast<std::size_t>(n + 1), Eigen::Vector2d::Constant(hi));
  return d;
}

// A point whose coordinates are each in one of the three parts (below lo, inside, above
// hi) of the box [lo, hi], at least `margin` from its edges.
std::vector<double> point_around_box(Rng& rng, double lo, double hi, double margin) {
  std::vector<double> p(2);
  for (double& v : p) {
    const int part = static_cast<int>(rng.uniform(0.0, 3.0));
    v = part == 0 ? rng.uniform(lo - 1.0, lo - margin)
                  : (part == 1 ? rng.uniform(lo + margin, hi - margin)
                               : rng.uniform(hi + margin, hi + 1.0));
  }
  return p;
}

TEST(NmpcCosts, JacobiansMatchCeresNumericDifferentiation) {
  Rng rng(3);
  constexpr double kDSafe = 0.1, kLo = -0.5, kHi = 0.5;
  int active_8d = 0, inactive_8d = 0, active_8f = 0, inactive_8f = 0;
  for (int trial = 0; trial < 40; ++trial) {
    auto r = [&](double lo, double hi) { return rng.uniform(lo, hi); };
    const NmpcStepData data = step_data(r(-3, 3), 2, kLo, kHi);
    std::vector<double> x{r(-3, 3), r(-3, 3)}, u{r(-2, 2), r(-2, 2), r(-2, 2), r(-2, 2)};
    std::vector<double> x1{r(-3, 3), r(-3, 3)}, u1{r(-2, 2), r(-2, 2), r(-2, 2), r(-2, 2)};
    const std::string at = " (trial " + std::to_string(trial) + ")";
    expect_jacobians_match(DynamicsConstraint(data, 0.02, 1e4), {x, u, x1}, "8b" + at);
    // J_O: away from f_O = 0, where |f_O| has its kink.
    const double fo = f_O(x[0], x[1], data.R, PlanarInput(u[0], u[1], u[2], u[3]), nullptr);
    if (std::abs(fo) > 1e-3) {
      for (int power : {0, 2, 3}) {
        expect_jacobians_match(ObservabilityCost(data, 0.021, 0.001, 1.0, power), {x, u},
                               "J_O on f_O / d^" + std::to_string(power) + at);
      }
    }
    expect_jacobians_match(CoordinationCost(data, 1), {x}, "J_C" + at);
    expect_jacobians_match(SmoothingCost(0.5), {u, u1}, "J_U" + at);
    // 8d: inside the circle (active); just outside it, within the cheap test's margin of
    // 1e-4 on d^2 (up to d = 0.100005; probed with steps under 1e-6) and past it (inactive); far.
    const double angle = r(-M_PI, M_PI);
    const double radii[4] = {r(0.02, 0.09), r(0.100002, 0.100003), r(0.1001, 0.11), r(1, 3)};
    const double radius = radii[trial % 4];
    const std::vector<double> near{radius * std::cos(angle), radius * std::sin(angle)};
    (radius < kDSafe ? active_8d : inactive_8d) += 1;
    const double step = trial % 4 == 1 ? 1e-9 : 1e-6;
    expect_jacobians_match(SafeDistanceConstraint(kDSafe, 1e4), {near}, "8d" + at, step);
    // 8f: each coordinate below, inside or above stage 1's box.
    const std::vector<double> around = point_around_box(rng, kLo, kHi, 0.01);
    const bool inside = std::all_of(around.begin(), around.end(),
                                    [&](double v) { return v > kLo && v < kHi; });
    (inside ? inactive_8f : active_8f) += 1;
    expect_jacobians_match(PositionBoundConstraint(data, 1, 1e4), {around}, "8f" + at);
    // The stage block composes them (p_{k+1} the 8d point, then the 8f point).
    for (const auto& next : {near, around}) {
      StageCost stage(std::make_unique<DynamicsConstraint>(data, 0.02, 1e4));
      stage.add(std::make_unique<ObservabilityCost>(data, 0.021, 0.001, 1.0, 2), NmpcReads::kStateInput);
      stage.add(std::make_unique<CoordinationCost>(data, 1), NmpcReads::kNextState);
      stage.add(std::make_unique<SafeDistanceConstraint>(kDSafe, 1e4), NmpcReads::kNextState);
      stage.add(std::make_unique<PositionBoundConstraint>(data, 1, 1e4), NmpcReads::kNextState);
      ASSERT_EQ(stage.num_residuals(), 2 + 1 + 2 + 1 + 2);
      if (std::abs(fo) > 1e-3) expect_jacobians_match(stage, {x, u, next}, "stage" + at, step);
    }
  }
  // Both sides of each hinge were probed.
  EXPECT_EQ(active_8d, 10);
  EXPECT_EQ(inactive_8d, 30);
  EXPECT_GT(active_8f, 5);
  EXPECT_GT(inactive_8f, 2);
}

// The hinges' residuals themselves: zero inside, the weighted excess outside.
TEST(NmpcCosts, HingesAreZeroInsideAndWeightedOutside) {
  const NmpcStepData data = step_data(0.0, 2, -0.5, 0.5);
  const PositionBoundConstraint box(data, 1, 1e4);
  const SafeDistanceConstraint circle(0.1, 1e4);
  auto eval = [](const ceres::CostFunction& f, std::vector<double> p) {
    const double* blocks[1] = {p.data()};
    std::vector<double> r(static_cast<std::size_t>(f.num_residuals()));
    f.Evaluate(blocks, r.data(), nullptr);
    return r;
  };
  EXPECT_EQ(eval(box, {0.2, -0.4}), (std::vector<double>{0.0, 0.0}));
  const std::vector<double> out = eval(box, {0.7, -0.8});
  EXPECT_NEAR(out[0], 100.0 * 0.2, 1e-12);
  EXPECT_NEAR(out[1], -100.0 * 0.3, 1e-12);
  EXPECT_EQ(eval(circle, {0.3, 0.0})[0], 0.0);
  EXPECT_EQ(eval(circle, {0.1001, 0.0})[0], 0.0);
  EXPECT_NEAR(eval(circle, {0.0, 0.04})[0], 100.0 * 0.06, 1e-12);
}

// The stage block writes its parts' Jacobians in place: every entry of a requested block is
// written (Ceres' buffers are not zeroed), and a block held constant (nullptr) changes nothing.
TEST(NmpcCosts, StageCostWritesEveryJacobianEntry) {
  const NmpcStepData data = step_data(0.7, 2, -0.04, 0.02);
  StageCost stage(std::make_unique<DynamicsConstraint>(data, 0.02, 1e4));
  stage.add(std::make_unique<ObservabilityCost>(data, 0.021, 0.001, 1.0), NmpcReads::kStateInput);
  stage.add(std::make_unique<CoordinationCost>(data, 1), NmpcReads::kNextState);
  stage.add(std::make_unique<SafeDistanceConstraint>(0.1, 1e4), NmpcReads::kNextState);
  stage.add(std::make_unique<PositionBoundConstraint>(data, 1, 1e4), NmpcReads::kNextState);
  const int m = stage.num_residuals();
  const double x[2] = {0.4, -0.3}, u[4] = {1.0, 0.2, -0.3, 1.1}, x1[2] = {0.03, -0.05};
  const double* params[3] = {x, u, x1};
  const int sizes[3] = {2, 4, 2};
  auto evaluate = [&](double fill, bool first_constant, std::vector<std::vector<double>>& jac,
                      std::vector<double>& r) {
    jac.clear();
    for (int b = 0; b < 3; ++b) jac.emplace_back(static_cast<std::size_t>(m * sizes[b]), fill);
    r.assign(static_cast<std::size_t>(m), fill);
    double* jp[3] = {first_constant ? nullptr : jac[0].data(), jac[1].data(), jac[2].data()};
    ASSERT_TRUE(stage.Evaluate(params, r.data(), jp));
  };
  std::vector<std::vector<double>> ref_jac, jac;
  std::vector<double> ref_r, r;
  evaluate(0.0, false, ref_jac, ref_r);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (bool first_constant : {false, true}) {
    evaluate(nan, first_constant, jac, r);
    EXPECT_EQ(r, ref_r);
    for (int b = first_constant ? 1 : 0; b < 3; ++b) EXPECT_EQ(jac[b], ref_jac[b]) << "block " << b;
    if (first_constant) {
      EXPECT_TRUE(std::all_of(jac[0].begin(), jac[0].end(), [](double v) { return std::isnan(v); }));
    }
  }
}

TEST(NmpcCosts, ObservabilityCostUsesTheAbsoluteValue) {
  const double psi = 0.3;
  const NmpcStepData data = step_data(psi, 1, -4.0, 4.0);
  const ObservabilityCost r(data, 0.021, 0.001, 1.0);
  const State x(1.0, 0.5, psi);
  PlanarInput v(1.0, 0.2, -0.3, 1.1);
  const double fo = f_O(x, v);
  ASSERT_GT(std::abs(fo), 0.1);
  // Swapping the sign of f_O (mirror the relative position) leaves the residual unchanged.
  const State mirrored(-1.0, -0.5, 0.3);
  ASSERT_NEAR(f_O(mirrored, v), -fo, 1e-12);
  double res_a, res_b;
  const double* pa[2] = {x.data(), v.data()};
  const double* pb[2] = {mirrored.data(), v.data()};
  r.Evaluate(pa, &res_a, nullptr);
  r.Evaluate(pb, &res_b, nullptr);
  EXPECT_NEAR(res_a, 0.021 / (std::abs(fo) + 0.001), 1e-15);
  EXPECT_DOUBLE_EQ(res_a, res_b);
}

std::vector<NmpcTermKind> kinds(const NmpcProblem& problem) {
  std::vector<NmpcTermKind> k;
  for (const NmpcTerm& t : problem.terms()) k.push_back(t.kind);
  return k;
}

// The description lists each term once, with its equation, imposed one way: 8c a fixed
// block, 8e bounds, the rest penalties; J_C only while a task is active.
TEST(NmpcProblem, ListsEachTermOnceWithItsEquation) {
  Config c = load_config(std::nullopt).config;
  c.nmpc.w_U = 0.5;
  NmpcProblem problem(c.nmpc);
  using K = NmpcTermKind;
  EXPECT_EQ(kinds(problem), (std::vector<K>{K::kDynamics, K::kObservability, K::kSafeDistance,
                                            K::kPositionBounds, K::kSmoothing, K::kInitialState,
                                            K::kInputBounds}));
  const char* equations[] = {"8b", "eq. 10", "8d", "8f", "eq. 12", "8c", "8e"};
  for (std::size_t i = 0; i < problem.terms().size(); ++i) {
    const NmpcTerm& t = problem.terms()[i];
    EXPECT_NE(std::string(t.label).find(equations[i]), std::string::npos) << t.label;
    const NmpcImposed expected = t.kind == K::kInitialState ? NmpcImposed::kFixed
                                 : t.kind == K::kInputBounds ? NmpcImposed::kBounds
                                                             : NmpcImposed::kPenalty;
    EXPECT_EQ(t.imposed, expected) << t.label;
  }
  c.task.scenario = "formation";
  Task task(c.task);
  ControllerInput in;
  in.estimate = State(1.0, 2.0, 0.3);
  in.task = &task;
  EXPECT_TRUE(problem.set_step(in));  // J_C came
  EXPECT_EQ(problem.terms()[2].kind, K::kCoordination);
  EXPECT_FALSE(problem.set_step(in));
  in.task = nullptr;
  EXPECT_TRUE(problem.set_step(in));  // and went
  EXPECT_EQ(kinds(problem).size(), 7u);
}

// The step data: x_0 = sat(x_hat) while uncertain (8c), the estimate once converged, R(psi)
// of x_0, and 8f's box widened from an x_0 outside it by what robot i wins back per stage.
TEST(NmpcProblem, StepDataFollowTheEstimate) {
  const Config c = load_config(std::nullopt).config;
  NmpcProblem problem(c.nmpc);
  ControllerInput in;
  in.estimate = State(6.0, -1.0, 0.4);
  in.covariance = Covariance::Identity();  // tr(P_xy) = 2 > 0.25: saturated
  problem.set_step(in);
  EXPECT_EQ(problem.plan().x[0], Eigen::Vector3d(4.0, -1.0, 0.4));
  EXPECT_EQ(problem.data().R.cos(), std::cos(0.4));
  in.covariance = Covariance::Identity() * 1e-3;
  problem.set_step(in);
  EXPECT_EQ(problem.plan().x[0], Eigen::Vector3d(6.0, -1.0, 0.4));
  const double back = 2.0 * c.nmpc.dt;  // min(|v_min|, v_max) delta_t
  for (int k : {0, 10, 50}) {
    const auto& hi = problem.data().p_upper[static_cast<std::size_t>(k)];
    EXPECT_DOUBLE_EQ(hi[0], std::max(6.0 - back * k, c.nmpc.p_max)) << "stage " << k;
    EXPECT_EQ(hi[1], c.nmpc.p_max);
    EXPECT_EQ(problem.data().p_lower[static_cast<std::size_t>(k)], Eigen::Vector2d::Constant(c.nmpc.p_min));
  }
}

}  // namespace
}  // namespace obsloc
