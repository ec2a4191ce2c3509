// The swarm's formation tracking figures (SwarmTally): each follower's distance to its slot
// (the paper's reference turned by formation_slot_angle about robot 0), RMSE from the slowest
// convergence on and over the last window, none without the formation task.
#include <cmath>

#include <gtest/gtest.h>

#include "obsloc/app/swarm_tally.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/io/config.hpp"

namespace obsloc {
namespace {

// A 20-s run of M robots sampled at 10 Hz: estimate errors of 1 m until t = 3 s (follower 1)
// and 6 s (the others), then 0; follower k's truth `offset(k, t)` metres off its slot along x.
SwarmTrialResult tally_run(const std::string& task_yaml, int robots, double (*offset)(int, double)) {
  const LoadedConfig cfg = load_config_text("trial:\n  duration: 20.0\n" + task_yaml, "test.yaml");
  SwarmTally tally(cfg.config, robots);
  for (int s = 0; s <= 200; ++s) {
    const double t = 0.1 * s;
    for (int k = 1; k < robots; ++k) {
      const Task slot(cfg.config.task, formation_slot_angle(k, robots));
      const Eigen::Vector2d p = slot.reference(t) + Eigen::Vector2d(offset(k, t), 0.0);
      const State truth(p[0], p[1], 0.3);
      const double e = t < (k == 1 ? 3.0 : 6.0) ? 1.0 : 0.0;
      tally.estimate(t, k, truth + State(e, e, 0.0), Covariance::Identity(), truth);
    }
  }
  SwarmTrialResult r;
  tally.fill(r);
  return r;
}

TEST(SwarmTracking, SlotDistanceAfterConvergenceAndOverTheLastWindow) {
  const std::string formation = "task:\n  scenario: formation\n  circle_start: 10.0\n";
  // Off by k x 0.1 m before 15 s, k x 0.2 m from then on.
  const auto r = tally_run(formation, 4, [](int k, double t) { return (t < 15.0 ? 0.1 : 0.2) * k; });
  ASSERT_TRUE(r.converged);
  ASSERT_TRUE(r.tracking_rmse_last && r.tracking_max_last && r.tracking_rmse_after_conv);
  // Last window (t > 15 s): 0.2, 0.4, 0.6 m.
  EXPECT_NEAR(*r.followers[0].tracking_rmse_last, 0.2, 1e-9);
  EXPECT_NEAR(*r.followers[2].tracking_rmse_last, 0.6, 1e-9);
  EXPECT_NEAR(*r.tracking_rmse_last, std::sqrt((0.04 + 0.16 + 0.36) / 3.0), 1e-9);
  EXPECT_NEAR(*r.tracking_max_last, 0.6, 1e-9);
  // From the slowest follower's convergence on, both phases: more than the first, less than
  // the last offsets' RMS, and the convergence time itself is the estimate's (6 s, not 3 s).
  ASSERT_TRUE(r.t_conv_slowest);
  EXPECT_GE(*r.t_conv_slowest, 5.9);
  EXPECT_GT(*r.tracking_rmse_after_conv, std::sqrt((0.01 + 0.04 + 0.09) / 3.0));
  EXPECT_LT(*r.tracking_rmse_after_conv, *r.tracking_rmse_last);
}

TEST(SwarmTracking, NoneWithoutTheFormationTask) {
  const auto r = tally_run("", 3, [](int, double) { return 0.5; });
  EXPECT_FALSE(r.tracking_rmse_last);
  EXPECT_FALSE(r.tracking_max_last);
  EXPECT_FALSE(r.tracking_rmse_after_conv);
  EXPECT_FALSE(r.followers[0].tracking_rmse_last);
}

TEST(SwarmTracking, TheSlotsAreThePolygonAboutRobotZero) {
  // A follower exactly on another follower's slot is far from its own.
  const std::string formation = "task:\n  scenario: formation\n  formation: [1.0, 0.0]\n  circle_start: 100.0\n";
  const auto r = tally_run(formation, 3, [](int k, double) { return k == 2 ? 2.0 : 0.0; });
  // Follower 2's slot is [1, 0] turned by pi: [-1, 0]; 2 m along x puts it on follower 1's.
  EXPECT_NEAR(*r.followers[0].tracking_rmse_last, 0.0, 1e-9);
  EXPECT_NEAR(*r.followers[1].tracking_rmse_last, 2.0, 1e-9);
}

}  // namespace
}  // namespace obsloc
