// The closed loop of one trial and its bookkeeping.
#include "obsloc/app/trial.hpp"

#include <chrono>
#include <limits>
#include <memory>
#include <optional>

#include "obsloc/app/controller_factory.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/app/trial_tally.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/io/message_sink.hpp"
#include "obsloc/io/records.hpp"
#include "obsloc/sim/simulator.hpp"

namespace obsloc {

Simulator trial_simulator(const SimParams& params, std::uint64_t seed,
                          const std::optional<double>& relative_yaw) {
  Simulator drawn(params, seed);
  if (!relative_yaw) return drawn;
  Pose pi = drawn.pose_i(), pj = drawn.pose_j();
  pi.yaw = 0.0;
  pj.yaw = *relative_yaw;
  return Simulator(params, pi, pj, seed);
}

TrialResult run_trial(const LoadedConfig& loaded, const TrialSpec& spec) {
  return run_trial(loaded, spec, TrialHooks{});
}

TrialResult run_trial(const LoadedConfig& loaded, const TrialSpec& spec, const TrialHooks& hooks) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Config& cfg = loaded.config;
  const double dt = cfg.trial.dt;
  const int steps = cfg.trial.steps();

  Simulator sim = trial_simulator(cfg.sim, spec.seed, spec.relative_yaw);
  EstimatorRunner estimator(cfg.estimator, cfg.ekf, dt);
  estimator.advance(0, Input::Zero(), 0.0, std::nullopt);  // the clock starts at step 0
  const Task task(cfg.task);
  std::unique_ptr<Controller> owned;
  if (hooks.controller == nullptr) owned = make_controller(spec.controller, cfg, spec.seed);
  Controller* const controller = hooks.controller != nullptr ? hooks.controller : owned.get();
  TrialSeries* const series = hooks.series;
  if (series != nullptr) series->reserve(steps);
  MessageSink sink(spec.log_path, spec.lcm_url);
  sink.write(run_meta(controller->name(), spec.seed, spec.trial_index, loaded));

  TrialTally tally(cfg);
  auto record = [&](std::int64_t step) {
    const std::int64_t utime = step_utime(step, dt);
    sink.write(truth_record(utime, sim));
    sink.write(estimate_record(estimator));
    tally.estimate(static_cast<double>(step) * dt, estimator.state(), sim.relative_truth());
    if (series != nullptr) {
      series->t.push_back(static_cast<double>(step) * dt);
      series->truth.push_back(sim.relative_truth());
      series->estimate.push_back(estimator.state());
      series->covariance.push_back(estimator.covariance());
    }
  };
  record(0);

  ControllerStatus status;
  for (std::int64_t k = 0; k < steps; ++k) {
    if (spec.progress && k % kProgressSteps == 0 && k > 0) spec.progress(k, steps);
    const double t = static_cast<double>(k) * dt;
    const std::int64_t utime = step_utime(k, dt);
    ControllerInput in;
    in.step = k;
    in.t = t;
    in.estimate = estimator.state();
    in.covariance = estimator.covariance();
    in.task = task.active() ? &task : nullptr;
    const Input u = controller->command(in, status);

    sink.write(CommandRecord{utime, u});
    sink.write(StatusRecord{utime, controller->name(), status});
    tally.command(u);
    tally.status(controller->name(), status);
    if (task.active()) {
      const ReferenceRecord ref = reference_record(utime, task, t);
      sink.write(ref);
      tally.tracking(t, sim.relative_truth().head<2>(), ref.p);
    }

    const Measurements m = sim.step(u);
    const std::int64_t utime_next = step_utime(k + 1, dt);
    sink.write(odometry_record(utime_next, 0, m));
    sink.write(odometry_record(utime_next, 1, m));
    if (m.has_range) sink.write(RangeRecord{utime_next, 0, 1, m.range});
    MeasurementTimes measured;  // a delay fault holds them back
    measured.velocities = step_utime(m.velocities_step, dt);
    measured.range = step_utime(m.range_step, dt);
    const std::optional<double> range = m.has_range ? std::optional<double>(m.range) : std::nullopt;
    estimator.advance(utime_next, m.velocities, m.height_j - m.height_i, range, measured, u);
    if (series != nullptr) {
      series->command.push_back(u);
      series->f_O.push_back(status.f_O);
      series->solve_ms.push_back(status.solve_ms);
      series->measured_velocities.push_back(m.velocities);
      series->range.push_back(range.value_or(std::numeric_limits<double>::quiet_NaN()));
      series->dh.push_back(m.height_j - m.height_i);
    }
    record(k + 1);
  }
  if (spec.progress) spec.progress(steps, steps);
  sink.finish();

  TrialResult result;
  result.controller = controller->name();
  result.seed = spec.seed;
  result.trial_index = spec.trial_index;
  tally.fill(result);
  result.estimator_restarts = estimator.restarts();
  result.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

nlohmann::ordered_json to_json(const TrialResult& r) {
  using json = nlohmann::ordered_json;
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  const char* axes[3] = {"x", "y", "psi"};
  json t_conv = json::object(), rmse = json::object();
  for (int a = 0; a < 3; ++a) {
    t_conv[axes[a]] = opt(r.metrics.axis[a].t_conv);
    rmse[axes[a]] = r.metrics.axis[a].rmse_last;
  }
  json j;
  j["controller"] = r.controller;
  j["seed"] = r.seed;
  j["trial"] = r.trial_index;
  j["t_conv"] = t_conv;
  j["rmse_last5"] = rmse;
  j["converged"] = r.metrics.converged_all();
  j["min_distance"] = r.min_distance;
  j["max_abs_input"] = r.max_abs_input;
  if (r.solve_ms) {
    j["solve_ms"] = json::object();
    j["solve_ms"]["median"] = r.solve_ms->median;
    j["solve_ms"]["p99"] = r.solve_ms->p99;
    j["solve_ms"]["max"] = r.solve_ms->max;
  } else {
    j["solve_ms"] = json::object();
    for (const char* k : {"median", "p99", "max"}) j["solve_ms"][k] = nullptr;
  }
  j["solver_failures"] = r.solver_failures;
  j["estimator_restarts"] = r.estimator_restarts;
  j["iterations_mean"] = r.iterations_mean;
  j["max_violation"] = json::object();
  j["max_violation"]["dynamics"] = r.max_violation_dynamics;
  j["max_violation"]["d_safe"] = r.max_violation_d_safe;
  j["max_violation"]["position"] = r.max_violation_position;
  j["tracking_rmse"] = json::object();
  j["tracking_rmse"]["before"] = opt(r.tracking_rmse_before);
  j["tracking_rmse"]["after"] = opt(r.tracking_rmse_after);
  j["wall_s"] = r.wall_s;
  return j;
}

}  // namespace obsloc
