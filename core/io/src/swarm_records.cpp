// Building the swarm's records.
#include "obsloc/io/swarm_records.hpp"

#include "obsloc/estimation/joint_swarm_estimator.hpp"

namespace obsloc {

SwarmEstimateRecord swarm_estimate_record(std::int64_t utime, const SwarmEstimator& estimator) {
  SwarmEstimateRecord r;
  r.utime = utime;
  r.estimator = estimator.name();
  const auto* joint = dynamic_cast<const JointSwarmEstimator*>(&estimator);
  for (int k = 1; k < estimator.robots(); ++k) {
    r.followers.push_back(FollowerEstimate{k, estimator.state(k), estimator.covariance(k),
                                           estimator.hypotheses(k), joint && joint->joined(k)});
  }
  return r;
}

SwarmTruthRecord swarm_truth_record(std::int64_t utime, const SwarmSimulator& sim) {
  SwarmTruthRecord r;
  r.utime = utime;
  r.poses = sim.poses();
  for (int k = 1; k < sim.robots(); ++k) r.relative.push_back(sim.relative_truth(k));
  return r;
}

}  // namespace obsloc
