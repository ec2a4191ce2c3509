// The swarm's closed loop and its metrics.
#include "obsloc/app/swarm_trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/swarm_controller_runner.hpp"
#include "obsloc/app/swarm_tally.hpp"
#include "obsloc/estimation/joint_swarm_estimator.hpp"
#include "obsloc/estimation/swarm_estimator.hpp"
#include "obsloc/io/message_sink.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/io/swarm_records.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/sim/range_schedule.hpp"
#include "obsloc/sim/swarm_simulator.hpp"

namespace obsloc {

SwarmTrialResult run_swarm_trial(const LoadedConfig& loaded, const TrialSpec& spec) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Config& cfg = loaded.config;
  const int M = cfg.sim.robots;
  if (M < 3) throw std::invalid_argument("a swarm trial needs sim.robots > 2 (2 is the pair trial)");
  SwarmControllerRunner controller(spec.controller, cfg, M, spec.seed);
  if (cfg.sim.faults.any()) throw std::invalid_argument("sim.robots > 2: sensor faults are the pair's only");
  if (spec.relative_yaw) throw std::invalid_argument("sim.robots > 2: --relative-yaw is the pair's example");

  const double dt = cfg.trial.dt;
  const int steps = cfg.trial.steps();
  const RangeSchedule schedule(ranging_pairs(M, cfg.sim.range_pairs), cfg.sim.range_period_steps);
  SwarmSimulator sim(cfg.sim, M, schedule, cfg.nmpc.d_safe, spec.seed);
  const auto estimator = make_swarm_estimator(cfg.estimator.swarm, M, cfg.estimator, cfg.ekf);
  MessageSink sink(spec.log_path, spec.lcm_url);
  sink.write(run_meta(spec.controller, spec.seed, spec.trial_index, loaded));

  SwarmTally tally(cfg, M);
  SwarmTrialResult r;
  r.controller = spec.controller;
  r.estimator = estimator->name();
  r.range_pairs = cfg.sim.range_pairs;
  r.seed = spec.seed;
  r.trial_index = spec.trial_index;
  r.robots = M;

  SwarmEstimateRecord estimate;  // what SWARM_ESTIMATE carries: the controller's input
  auto record = [&](std::int64_t step) {
    const std::int64_t utime = step_utime(step, dt);
    sink.write(swarm_truth_record(utime, sim));
    estimate = swarm_estimate_record(utime, *estimator);
    sink.write(estimate);
    for (int k = 1; k < M; ++k) {
      tally.estimate(static_cast<double>(step) * dt, k, estimator->state(k), estimator->covariance(k),
                     sim.relative_truth(k));
    }
    tally.poses(sim.poses());
  };
  record(0);
  for (std::int64_t k = 0; k < steps; ++k) {
    if (spec.progress && k % kProgressSteps == 0 && k > 0) spec.progress(k, steps);
    const std::int64_t utime = step_utime(k, dt);
    const std::vector<BodyVelocity>& u = controller.command(estimate, k, static_cast<double>(k) * dt);
    if (controller.reports_status()) sink.write(StatusRecord{utime, spec.controller, controller.status()});
    sink.write(SwarmCommandRecord{utime, spec.controller, u});
    const SwarmMeasurements m = sim.step(u);
    const std::int64_t utime_next = step_utime(k + 1, dt);
    for (int robot = 0; robot < M; ++robot) {
      const BodyVelocity& v = m.velocities[static_cast<std::size_t>(robot)];
      sink.write(OdometryRecord{utime_next, robot, v[0], v[1], v[2], m.heights[static_cast<std::size_t>(robot)]});
    }
    estimator->predict(m.velocities, dt);
    if (m.range_pair) {
      sink.write(RangeRecord{utime_next, m.range_pair->a, m.range_pair->b, m.range});
      estimator->update(*m.range_pair, m.range, m.heights);
      ++r.ranges;
    }
    record(k + 1);
  }
  if (spec.progress) spec.progress(steps, steps);
  sink.finish();

  tally.fill(r);
  if (const auto* joint = dynamic_cast<const JointSwarmEstimator*>(estimator.get())) {
    r.reseeds = joint->reseeds();
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return r;
}

nlohmann::ordered_json to_json(const SwarmTrialResult& r) {
  using json = nlohmann::ordered_json;
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  const char* axes[3] = {"x", "y", "psi"};
  json j;
  j["controller"] = r.controller;
  j["seed"] = r.seed;
  j["trial"] = r.trial_index;
  j["robots"] = r.robots;
  j["estimator"] = r.estimator;
  j["range_pairs"] = r.range_pairs;
  j["converged"] = r.converged;
  j["t_conv_slowest"] = opt(r.t_conv_slowest);
  j["rmse_pooled"] = json::object();
  for (int a = 0; a < 3; ++a) j["rmse_pooled"][axes[a]] = r.rmse_pooled[a];
  j["nees_mean"] = r.nees_mean;
  j["min_distance"] = r.min_distance;
  j["ranges"] = r.ranges;
  j["reseeds"] = r.reseeds;
  j["tracking"] = {{"rmse_after_convergence", opt(r.tracking_rmse_after_conv)},
                   {"rmse_last5", opt(r.tracking_rmse_last)},
                   {"max_last5", opt(r.tracking_max_last)}};
  j["followers"] = json::object();
  for (const FollowerResult& f : r.followers) {
    json fj;
    fj["t_conv"] = opt(f.t_conv);
    for (int a = 0; a < 3; ++a) {
      fj["t_conv_axis"][axes[a]] = opt(f.metrics.axis[static_cast<std::size_t>(a)].t_conv);
      fj["rmse_last5"][axes[a]] = f.metrics.axis[static_cast<std::size_t>(a)].rmse_last;
    }
    fj["nees_mean"] = f.nees_mean;
    fj["tracking_rmse_last5"] = opt(f.tracking_rmse_last);
    j["followers"][std::to_string(f.robot)] = fj;
  }
  j["wall_s"] = r.wall_s;
  return j;
}

}  // namespace obsloc
