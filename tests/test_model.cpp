// The relative model (eq. 1-3) and observability (eq. 5-6).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "obsloc/model/observability.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/relative_model.hpp"
#include "obsloc/model/rng.hpp"

namespace obsloc {
namespace {

State random_state(Rng& rng) {
  return State(rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-3.1, 3.1));
}
PlanarInput random_planar(Rng& rng) {
  return PlanarInput(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
}
Input random_input(Rng& rng) {
  Input u;
  for (int k = 0; k < 6; ++k) u[k] = rng.uniform(-2, 2);
  return u;
}

TEST(RelativeModel, ZeroYawRatesGiveEquationOne) {
  const State x(1.0, 2.0, 0.7);
  const Input u = to_input(PlanarInput(0.3, -0.4, 1.1, 0.5));
  const Eigen::Vector3d f = relative_dynamics(x, u);
  const double c = std::cos(0.7), s = std::sin(0.7);
  EXPECT_NEAR(f[0], c * 1.1 - s * 0.5 - 0.3, 1e-15);
  EXPECT_NEAR(f[1], s * 1.1 + c * 0.5 + 0.4, 1e-15);
  EXPECT_EQ(f[2], 0.0);
}

TEST(RelativeModel, JacobiansMatchCentralDifferences) {
  Rng rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const State x = random_state(rng);
    const Input u = random_input(rng);
    const Eigen::Matrix3d A = relative_dynamics_jacobian_state(x, u);
    const Eigen::Matrix<double, 3, 6> B = relative_dynamics_jacobian_input(x, u);
    const double h = 1e-6;
    for (int i = 0; i < 3; ++i) {
      State dx = State::Zero();
      dx[i] = h;
      const Eigen::Vector3d num =
          (relative_dynamics(State(x + dx), u) - relative_dynamics(State(x - dx), u)) / (2 * h);
      EXPECT_LT((A.col(i) - num).norm(), 1e-7) << "state column " << i;
    }
    for (int i = 0; i < 6; ++i) {
      Input du = Input::Zero();
      du[i] = h;
      const Eigen::Vector3d num =
          (relative_dynamics(x, Input(u + du)) - relative_dynamics(x, Input(u - du))) / (2 * h);
      EXPECT_LT((B.col(i) - num).norm(), 1e-7) << "input column " << i;
    }
  }
}

TEST(RelativeModel, DiscretePredictionIsForwardEuler) {
  const State x(1.0, -2.0, 0.3);
  Input u;
  u << 0.5, -0.2, 0.1, 1.0, 0.4, -0.3;
  const double dt = 0.01;
  const State next = predict_state(x, u, dt);
  EXPECT_LT((next - (x + dt * relative_dynamics(x, u))).norm(), 1e-15);
  const Eigen::Matrix3d A = prediction_jacobian_state(x, u, dt);
  EXPECT_LT((A - (Eigen::Matrix3d::Identity() + dt * relative_dynamics_jacobian_state(x, u))).norm(), 1e-15);
}

TEST(RangeModel, HeightsEnterTheRange) {
  const State x(3.0, 4.0, 0.0);
  EXPECT_DOUBLE_EQ(range_model(x, 0.0), 5.0);
  EXPECT_DOUBLE_EQ(range_model(x, 12.0), 13.0);
  const Eigen::RowVector3d H = range_jacobian(x, 12.0);
  EXPECT_NEAR(H[0], 3.0 / 13.0, 1e-15);
  EXPECT_NEAR(H[1], 4.0 / 13.0, 1e-15);
  EXPECT_EQ(H[2], 0.0);
  EXPECT_TRUE(range_jacobian(State::Zero(), 0.0).isZero());
}

// Eq. 6 is det O for h = (x^2 + y^2) / 2 with constant inputs and zero yaw rates.
TEST(Observability, ClosedFormEqualsDeterminantOfHalfSquaredRange) {
  Rng rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const State x = random_state(rng);
    const PlanarInput v = random_planar(rng);
    const double det = observability_matrix(HalfSquaredRange{}, x, to_input(v)).determinant();
    const double fo = f_O(x, v);
    EXPECT_NEAR(det, fo, 1e-9 * std::max(1.0, std::abs(fo)));
  }
}

// For h = d (eq. 2, heights included) det O = f_O / d^3.
TEST(Observability, RangeMeasurementDeterminantIsClosedFormOverDCubed) {
  Rng rng(13);
  for (int trial = 0; trial < 200; ++trial) {
    const State x = random_state(rng);
    const PlanarInput v = random_planar(rng);
    const double dh = trial % 2 == 0 ? 0.0 : rng.uniform(-1.5, 1.5);
    const double d = range_model(x, dh);
    const double det = observability_matrix(Range{dh}, x, to_input(v)).determinant();
    const double expected = f_O(x, v) / (d * d * d);
    EXPECT_NEAR(det, expected, 1e-9 * std::max(1.0, std::abs(expected)));
  }
}

// The paper's printed expression of eq. 6, term by term, against the factored form.
TEST(Observability, FactoredFormEqualsPrintedExpression) {
  Rng rng(17);
  for (int trial = 0; trial < 100; ++trial) {
    const State x = random_state(rng);
    const PlanarInput v = random_planar(rng);
    const double c = std::cos(x[2]), s = std::sin(x[2]);
    const double vix = v[0], viy = v[1], vjx = v[2], vjy = v[3], px = x[0], py = x[1];
    const double printed =
        -2.0 * (-vix * vjx * s + viy * vjx * c - vix * vjy * c - viy * vjy * s) *
        (-vjx * py * c + vjy * py * s + vix * py + vjx * px * s + vjy * px * c - viy * px);
    EXPECT_NEAR(f_O(x, v), printed, 1e-12 * std::max(1.0, std::abs(printed)));
  }
}

TEST(Observability, AnalyticGradientMatchesCentralDifferences) {
  Rng rng(19);
  for (int trial = 0; trial < 50; ++trial) {
    const State x = random_state(rng);
    const PlanarInput v = random_planar(rng);
    Eigen::Matrix<double, 1, 7> g;
    f_O(x, v, &g);
    Eigen::Matrix<double, 7, 1> z;
    z << x, v;
    const double h = 1e-6;
    for (int i = 0; i < 7; ++i) {
      Eigen::Matrix<double, 7, 1> zp = z, zm = z;
      zp[i] += h;
      zm[i] -= h;
      const double num = (f_O(zp.head<3>(), zp.tail<4>()) - f_O(zm.head<3>(), zm.tail<4>())) / (2 * h);
      EXPECT_NEAR(g[i], num, 1e-6 * std::max(1.0, std::abs(num))) << "component " << i;
    }
  }
}

double smallest_singular_ratio(const Eigen::Matrix3d& o) {
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(o).singularValues();
  return sv[2] / std::max(sv[0], 1e-300);
}

TEST(Observability, UnobservableWhenEitherRobotHoversOrTheyAreCoLocated) {
  const State x(1.5, -0.7, 0.4);
  const PlanarInput moving(0.8, -1.2, 1.5, 0.3);
  PlanarInput i_hovers = moving;
  i_hovers.head<2>().setZero();
  PlanarInput j_hovers = moving;
  j_hovers.tail<2>().setZero();
  const State co_located(0.0, 0.0, 0.4);

  EXPECT_GT(std::abs(f_O(x, moving)), 0.1);  // the generic case is observable
  EXPECT_GT(smallest_singular_ratio(observability_matrix(HalfSquaredRange{}, x, to_input(moving))), 1e-3);

  for (const auto& [state, v, what] :
       {std::make_tuple(x, i_hovers, "i hovers"), std::make_tuple(x, j_hovers, "j hovers"),
        std::make_tuple(co_located, moving, "co-located")}) {
    EXPECT_EQ(f_O(state, v), 0.0) << what;
    EXPECT_LT(smallest_singular_ratio(observability_matrix(HalfSquaredRange{}, state, to_input(v))), 1e-12)
        << what;
  }
  // Purely radial relative motion (v_rel parallel to p) is unobservable too.
  const State on_x(2.0, 0.0, 0.0);
  const PlanarInput radial(0.5, 0.0, 1.5, 0.0);
  EXPECT_NEAR(f_O(on_x, radial), 0.0, 1e-15);
}

}  // namespace
}  // namespace obsloc
