// The relative model (eq. 1-3) and observability (eq. 5-6), of a pair and of two followers.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "obsloc/model/angles.hpp"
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

// Two followers k, l of robot 0 and their relative state x_kl, from three world poses.
struct ThreePoses {
  State x_0k, x_0l, x_kl;
};
ThreePoses three_poses(Rng& rng) {
  const State w0 = random_state(rng), wk = random_state(rng), wl = random_state(rng);
  // Robot b's pose [x, y, yaw] in robot a's frame.
  auto relative = [](const State& a, const State& b) {
    const Eigen::Vector2d p = Rotation2d(a[2]).unrotate(b[0] - a[0], b[1] - a[1]);
    return State(p[0], p[1], b[2] - a[2]);
  };
  return {relative(w0, wk), relative(w0, wl), relative(wk, wl)};
}

TEST(Observability, FollowerPairStateIsTheFollowersRelativePose) {
  Rng rng(23);
  for (int trial = 0; trial < 100; ++trial) {
    const ThreePoses poses = three_poses(rng);
    const State x_kl = follower_pair_state(poses.x_0k, poses.x_0l);
    EXPECT_LT((x_kl.head<2>() - poses.x_kl.head<2>()).norm(), 1e-12);
    EXPECT_NEAR(wrap_angle(x_kl[2] - poses.x_kl[2]), 0.0, 1e-12);
  }
}

// The joint state z = [x_0k, x_0l] of two followers as robot 0 holds it, under eq. 1 for
// the pairs 0-k and 0-l (zero yaw rates). u packs the three planar velocities
// [v_0, v_k, v_l] into Input's six entries.
struct TwoFollowersDynamics {
  template <typename T>
  Eigen::Matrix<T, 6, 1> operator()(const Eigen::Matrix<T, 6, 1>& z, const Input& u) const {
    const Eigen::Matrix<T, 3, 1> x_0k = z.template head<3>(), x_0l = z.template tail<3>();
    Eigen::Matrix<T, 6, 1> zdot;
    zdot << relative_dynamics(x_0k, to_input(PlanarInput(u[0], u[1], u[2], u[3]))),
        relative_dynamics(x_0l, to_input(PlanarInput(u[0], u[1], u[4], u[5])));
    return zdot;
  }
};
// The followers' range, h = ||p_0l - p_0k||^2 / 2 (HalfSquaredRange of the pair k-l).
struct HalfSquaredFollowerRange {
  template <typename T>
  T operator()(const Eigen::Matrix<T, 6, 1>& z) const {
    const T dx = z[3] - z[0], dy = z[4] - z[1];
    return constant<T>(0.5) * (dx * dx + dy * dy);
  }
};
// Their range of eq. 2 with a height difference (range_model.hpp's follower_range_model).
struct FollowerRange {
  double dh = 0.0;
  template <typename T>
  T operator()(const Eigen::Matrix<T, 6, 1>& z) const {
    return follower_range_model<T>(z.template head<3>(), z.template tail<3>(), dh);
  }
};

// O of the follower range over robot 0's joint state z (3 x 6, eq. 5 with robot 0 moving
// too): its rows depend on z through x_kl alone, so O_z = O_kl dx_kl/dz, and the minor of
// x_0l's columns is det O_kl (dx_kl/dx_0l = diag(R(psi_0k)^T, 1)), that of x_0k's columns
// -det O_kl. Eq. 6 for the pair k-l is then f_O^{kl}, whatever robot 0's velocity.
TEST(Observability, FollowerPairClosedFormEqualsTheLieDerivativeMatrixOfTheJointState) {
  Rng rng(29);
  for (int trial = 0; trial < 100; ++trial) {
    const ThreePoses poses = three_poses(rng);
    Eigen::Matrix<double, 6, 1> z;
    z << poses.x_0k, poses.x_0l;
    const PlanarInput v0 = random_planar(rng), v_kl = random_planar(rng);
    const Input u = (Input() << v0.head<2>(), v_kl).finished();
    const double fo = f_O_kl(poses.x_0k, poses.x_0l, v_kl);
    const double tol = 1e-9 * std::max(1.0, std::abs(fo));
    const Eigen::Matrix<double, 3, 6> o =
        observability_codistribution<6>(HalfSquaredFollowerRange{}, TwoFollowersDynamics{}, z, {u});
    EXPECT_NEAR(o.rightCols<3>().determinant(), fo, tol) << "trial " << trial;
    EXPECT_NEAR(o.leftCols<3>().determinant(), -fo, tol) << "trial " << trial;
    // And the pair's own f_O (eq. 6) on x_kl with the input [v_k, v_l].
    EXPECT_NEAR(f_O(poses.x_kl, v_kl), fo, tol);
    // For the range itself (eq. 2, heights included) det O = f_O^{kl} / d^3, as for a pair.
    const double dh = trial % 2 == 0 ? 0.0 : rng.uniform(-1.5, 1.5);
    const double d = follower_range_model(poses.x_0k, poses.x_0l, dh);
    const Eigen::Matrix<double, 3, 6> o_d =
        observability_codistribution<6>(FollowerRange{dh}, TwoFollowersDynamics{}, z, {u});
    const double expected = fo / (d * d * d);
    EXPECT_NEAR(o_d.rightCols<3>().determinant(), expected, 1e-9 * std::max(1.0, std::abs(expected)));
  }
}

TEST(Observability, FollowerPairGradientMatchesCentralDifferences) {
  Rng rng(31);
  for (int trial = 0; trial < 50; ++trial) {
    const ThreePoses poses = three_poses(rng);
    const PlanarInput v_kl = random_planar(rng);
    Eigen::Matrix<double, 1, 10> g;
    const double fo = f_O_kl(poses.x_0k, poses.x_0l, v_kl, &g);
    EXPECT_EQ(fo, f_O_kl(poses.x_0k, poses.x_0l, v_kl));
    Eigen::Matrix<double, 10, 1> z;
    z << poses.x_0k, poses.x_0l, v_kl;
    auto at = [](const Eigen::Matrix<double, 10, 1>& q) {
      return f_O_kl(q.segment<3>(0), q.segment<3>(3), q.segment<4>(6));
    };
    const double h = 1e-6;
    for (int i = 0; i < 10; ++i) {
      Eigen::Matrix<double, 10, 1> zp = z, zm = z;
      zp[i] += h;
      zm[i] -= h;
      const double num = (at(zp) - at(zm)) / (2 * h);
      EXPECT_NEAR(g[i], num, 1e-6 * std::max(1.0, std::abs(num))) << "component " << i;
    }
  }
}

// Unobservable as a pair is: either follower hovering, the two at one place, or moving radially.
TEST(Observability, FollowerPairUnobservableWhenAFollowerHoversOrTheyMeet) {
  const State x_0k(1.0, 0.5, 0.3), x_0l(-0.5, 2.0, -1.1);
  const PlanarInput moving(0.8, -1.2, 1.5, 0.3);
  EXPECT_GT(std::abs(f_O_kl(x_0k, x_0l, moving)), 0.1);
  EXPECT_EQ(f_O_kl(x_0k, x_0l, PlanarInput(0.0, 0.0, 1.5, 0.3)), 0.0);
  EXPECT_EQ(f_O_kl(x_0k, x_0l, PlanarInput(0.8, -1.2, 0.0, 0.0)), 0.0);
  EXPECT_EQ(f_O_kl(x_0k, State(1.0, 0.5, -1.1), moving), 0.0);
}

}  // namespace
}  // namespace obsloc
