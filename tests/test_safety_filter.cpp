// The swarm's barrier filter on 8d (safety_filter.hpp): the nearest commands under which no
// pair closes faster than rate x its margin, in each robot's own frame, inside the box.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "obsloc/control/safety_filter.hpp"

namespace obsloc {
namespace {

// d/dt |p_ab| under the commands (robot 0's frame, yaw rates zero).
double closing_rate(const Eigen::VectorXd& u, const std::vector<double>& yaw, const SafetyPair& pair) {
  auto world = [&](int r) {
    const double c = std::cos(yaw[static_cast<std::size_t>(r)]), s = std::sin(yaw[static_cast<std::size_t>(r)]);
    const Eigen::Vector2d v = u.segment<2>(2 * r);
    return Eigen::Vector2d(c * v[0] - s * v[1], s * v[0] + c * v[1]);
  };
  return pair.p.normalized().dot(world(pair.b) - world(pair.a));
}

TEST(SafetyFilter, AHeadOnPairClosesNoFasterThanTheBarrierAllowsSharingTheChange) {
  Eigen::VectorXd u(4);
  u << 1.0, 0.3, -1.0, 0.3;  // closing at 2 m/s along x, both drifting along y
  const std::vector<double> yaw{0.0, 0.0};
  const SafetyPair pair{0, 1, Eigen::Vector2d(1.0, 0.0), 0.2};
  const auto r = filter_swarm_commands(u, yaw, {pair}, 2.0, -2.0, 2.0);
  // Allowed: 2 (1 - 0.2) = 1.6 m/s; the least change takes 0.2 m/s off each robot's x.
  EXPECT_NEAR(closing_rate(r.u, yaw, pair), -1.6, 1e-9);
  EXPECT_NEAR(r.u[0], 0.8, 1e-9);
  EXPECT_NEAR(r.u[2], -0.8, 1e-9);
  EXPECT_NEAR(r.u[1], 0.3, 1e-9);  // along the barrier's tangent: untouched
  EXPECT_NEAR(r.u[3], 0.3, 1e-9);
  EXPECT_EQ(r.active, 1);
  EXPECT_LE(r.max_residual, 1e-9);
}

TEST(SafetyFilter, CommandsThatKeepTheMarginAreLeftAsTheyAre) {
  Eigen::VectorXd u(6);
  u << 0.5, -0.2, 1.0, 0.4, -1.5, 2.0;
  const std::vector<double> yaw{0.0, 1.0, -2.0};
  const std::vector<SafetyPair> pairs{{0, 1, Eigen::Vector2d(3.0, 1.0), 0.2},
                                      {0, 2, Eigen::Vector2d(-2.0, 2.5), 0.2},
                                      {1, 2, Eigen::Vector2d(-5.0, 1.5), 0.3}};
  for (const auto& p : pairs) ASSERT_GT(closing_rate(u, yaw, p), -2.0 * (p.p.norm() - p.radius));
  const auto r = filter_swarm_commands(u, yaw, pairs, 2.0, -2.0, 2.0);
  EXPECT_EQ(r.u, u);
  EXPECT_EQ(r.active, 0);
  // rate 0: off, but the box still holds.
  Eigen::VectorXd wide = u;
  wide[0] = 3.0;
  const Eigen::VectorXd clipped = wide.cwiseMin(2.0).cwiseMax(-2.0);
  EXPECT_EQ(filter_swarm_commands(wide, yaw, pairs, 0.0, -2.0, 2.0).u, clipped);
}

TEST(SafetyFilter, EachRobotsBodyVelocityIsTurnedByItsYaw) {
  // Robot 1 is above robot 0 and yawed by pi/2: its body -x is robot 0's -y, towards robot 0.
  Eigen::VectorXd u(4);
  u << 0.0, 0.0, -2.0, 0.0;
  const std::vector<double> yaw{0.0, M_PI / 2};
  const SafetyPair pair{0, 1, Eigen::Vector2d(0.0, 0.5), 0.1};
  ASSERT_NEAR(closing_rate(u, yaw, pair), -2.0, 1e-12);
  const auto r = filter_swarm_commands(u, yaw, {pair}, 1.0, -2.0, 2.0);
  EXPECT_NEAR(closing_rate(r.u, yaw, pair), -0.4, 1e-9);  // 1 (0.5 - 0.1)
  EXPECT_NEAR(r.u[1], -0.8, 1e-9);   // robot 0 backs off along its -y, half the change
  EXPECT_NEAR(r.u[2], -1.2, 1e-9);   // robot 1 slows along its body x
  EXPECT_NEAR(r.u[0], 0.0, 1e-9);
  EXPECT_NEAR(r.u[3], 0.0, 1e-9);
}

TEST(SafetyFilter, ThreeRobotsInARowAllBarriersHoldInsideTheBox) {
  // Robots 0, 1, 2 on a line 0.3 m apart, the outer ones flying at the middle one.
  Eigen::VectorXd u(6);
  u << 2.0, 0.0, 0.0, 0.0, -2.0, 0.0;
  const std::vector<double> yaw{0.0, 0.0, 0.0};
  const std::vector<SafetyPair> pairs{{0, 1, Eigen::Vector2d(0.3, 0.0), 0.2},
                                      {0, 2, Eigen::Vector2d(0.6, 0.0), 0.2},
                                      {1, 2, Eigen::Vector2d(0.3, 0.0), 0.2}};
  const auto r = filter_swarm_commands(u, yaw, pairs, 5.0, -2.0, 2.0);
  for (const auto& p : pairs) EXPECT_GE(closing_rate(r.u, yaw, p), -5.0 * (p.p.norm() - p.radius) - 1e-9);
  EXPECT_LE(r.u.cwiseAbs().maxCoeff(), 2.0);
  EXPECT_LE(r.max_residual, 1e-9);
  // Symmetric: the middle robot stays put, the outer ones close on it at 0.5 m/s each.
  EXPECT_NEAR(r.u[2], 0.0, 1e-6);
  EXPECT_NEAR(r.u[0], -r.u[4], 1e-6);
  EXPECT_NEAR(r.u[0], 0.5, 1e-6);
}

TEST(SafetyFilter, APairInsideItsRadiusIsPushedApartAndAnInfeasibleBoxIsReported) {
  Eigen::VectorXd u = Eigen::VectorXd::Zero(4);
  const std::vector<double> yaw{0.0, 0.0};
  const SafetyPair inside{0, 1, Eigen::Vector2d(0.05, 0.0), 0.2};
  auto r = filter_swarm_commands(u, yaw, {inside}, 2.0, -2.0, 2.0);
  EXPECT_NEAR(closing_rate(r.u, yaw, inside), 0.3, 1e-9);  // separating at 2 (0.2 - 0.05)
  r = filter_swarm_commands(u, yaw, {inside}, 20.0, -1.0, 1.0);  // needs 3 m/s, the box gives 2
  EXPECT_NEAR(r.max_residual, 1.0, 1e-6);
  EXPECT_LE(r.u.cwiseAbs().maxCoeff(), 1.0);
}

}  // namespace
}  // namespace obsloc
