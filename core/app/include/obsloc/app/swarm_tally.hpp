// A swarm run's figures against its truth, gathered the same way by the in-process swarm
// trial and the replay of a swarm log: every follower's error and NEES per sample, its
// distance to its formation slot (the formation task), the closest approach of any two
// robots, then the metrics of docs/swarm.md.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "obsloc/app/swarm_trial.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/types.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {

class SwarmTally {
 public:
  SwarmTally(const Config& config, int robots);

  // At time t (s): follower k's (1..M-1) estimate, covariance and true relative state (and,
  // with the formation task, the truth's distance to k's slot at t).
  void estimate(double t, int k, const State& x, const Covariance& P, const State& truth);
  // Every robot's world pose at a sample (for the closest approach).
  void poses(const std::vector<Pose>& poses);

  bool empty() const { return times_.empty(); }
  // Fills r's followers, converged, t_conv_slowest, rmse_pooled, nees_mean, min_distance,
  // and with the formation task the slot tracking after convergence.
  void fill(SwarmTrialResult& r) const;

 private:
  MetricsParams metrics_;
  int robots_;
  std::vector<double> times_;
  std::vector<std::vector<Eigen::Vector3d>> errors_;  // per follower
  std::vector<std::vector<double>> nees_;
  std::vector<Task> slots_;                           // per follower; empty: no formation task
  std::vector<std::vector<double>> slot_sq_;          // per follower: |p_0k - p~_k(t)|^2
  double min_distance_ = 0.0;
  bool any_pose_ = false;
};

}  // namespace obsloc
