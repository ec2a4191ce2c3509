// The closed loop of one trial and its bookkeeping.
#include "obsloc/app/trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "obsloc/model/angles.hpp"
#include "obsloc/app/controller_factory.hpp"
#include "obsloc/estimation/estimator.hpp"
#include "obsloc/estimation/estimator_runner.hpp"
#include "obsloc/io/message_sink.hpp"
#include "obsloc/io/messages.hpp"
#include "obsloc/sim/simulator.hpp"
#include "obsloc/control/task.hpp"
#include "obsloc/app/version.hpp"

#include "obsloc/controller_status_t.hpp"
#include "obsloc/formation_reference_t.hpp"
#include "obsloc/ground_truth_t.hpp"
#include "obsloc/odometry_t.hpp"
#include "obsloc/range_t.hpp"
#include "obsloc/relative_estimate_t.hpp"
#include "obsloc/trial_meta_t.hpp"
#include "obsloc/velocity_command_t.hpp"

namespace obsloc {

std::string obsloc_version() { return std::string(kObslocVersion) + " (" + kObslocGitRevision + ")"; }

TrialResult run_trial(const LoadedConfig& loaded, const TrialSpec& spec) {
  const auto wall_start = std::chrono::steady_clock::now();
  const Config& cfg = loaded.config;
  const double dt = cfg.trial.dt;
  const int steps = cfg.trial.steps();

  Simulator sim = [&] {
    Simulator drawn(cfg.sim, spec.seed);
    if (!spec.relative_yaw) return drawn;
    Pose pi = drawn.pose_i(), pj = drawn.pose_j();
    pi.yaw = 0.0;
    pj.yaw = *spec.relative_yaw;
    return Simulator(cfg.sim, pi, pj, spec.seed);
  }();
  EstimatorRunner estimator(cfg.estimator, cfg.ekf, dt);
  estimator.advance(0, Input::Zero(), 0.0, std::nullopt);  // the clock starts at step 0
  const Task task(cfg.task);
  std::unique_ptr<Controller> controller = make_controller(spec.controller, cfg, spec.seed);
  MessageSink sink(spec.log_path, spec.lcm_url);

  obsloc::trial_meta_t meta{};
  meta.utime = 0;
  meta.controller = controller->name();
  meta.seed = static_cast<std::int64_t>(spec.seed);
  meta.trial = spec.trial_index;
  meta.scenario = cfg.task.scenario;
  meta.obsloc_version = obsloc_version();
  meta.config_yaml = loaded.yaml;
  sink.emit("TRIAL_META", 0, meta);

  std::vector<double> times;
  std::vector<Eigen::Vector3d> errors;
  times.reserve(static_cast<std::size_t>(steps) + 1);
  errors.reserve(static_cast<std::size_t>(steps) + 1);
  std::vector<double> solve_ms;
  TrialResult result;
  result.controller = controller->name();
  result.seed = spec.seed;
  result.trial_index = spec.trial_index;
  result.min_distance = sim.relative_truth().head<2>().norm();
  double iterations_sum = 0.0;
  double track_sq[2] = {0.0, 0.0};
  int track_n[2] = {0, 0};

  auto record = [&](std::int64_t step, const MeasurementUpdate& update) {
    const std::int64_t utime = step_utime(step, dt);
    sink.emit("GROUND_TRUTH", utime, truth_message(utime, sim));
    sink.emit("RELATIVE_ESTIMATE", utime,
              estimate_message(utime, estimator.state(), estimator.covariance(), estimator.hypotheses(), update));
    const State truth = sim.relative_truth();
    Eigen::Vector3d e = estimator.state() - truth;
    e[2] = wrap_angle(e[2]);
    times.push_back(static_cast<double>(step) * dt);
    errors.push_back(e);
    result.min_distance = std::min(result.min_distance, truth.head<2>().norm());
  };
  record(0, MeasurementUpdate{});

  ControllerStatus status;
  for (std::int64_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    const std::int64_t utime = step_utime(k, dt);
    ControllerInput in;
    in.step = k;
    in.t = t;
    in.estimate = estimator.state();
    in.covariance = estimator.covariance();
    in.task = task.active() ? &task : nullptr;
    const Input u = controller->command(in, status);

    sink.emit("VELOCITY_COMMAND", utime, command_message(utime, u));
    sink.emit("CONTROLLER_STATUS", utime, status_message(utime, controller->name(), status));
    if (task.active()) {
      obsloc::formation_reference_t ref{};
      ref.utime = utime;
      const Eigen::Vector2d p_ref = task.reference(t);
      ref.x = p_ref[0];
      ref.y = p_ref[1];
      ref.weight = task.weight();
      sink.emit("FORMATION_REFERENCE", utime, ref);
      const double e2 = (sim.relative_truth().head<2>() - p_ref).squaredNorm();
      const int phase = t < cfg.task.circle_start ? 0 : 1;
      track_sq[phase] += e2;
      ++track_n[phase];
    }
    result.max_abs_input =
        std::max({result.max_abs_input, std::abs(u[kVix]), std::abs(u[kViy]),
                  std::abs(u[kVjx]), std::abs(u[kVjy])});
    if (controller->name() == "nmpc") solve_ms.push_back(status.solve_ms);
    iterations_sum += status.iterations;
    result.max_violation_dynamics = std::max(result.max_violation_dynamics, status.max_violation_dynamics);
    result.max_violation_d_safe = std::max(result.max_violation_d_safe, status.max_violation_d_safe);
    result.max_violation_position = std::max(result.max_violation_position, status.max_violation_position);

    const Measurements m = sim.step(u);
    const std::int64_t utime_next = step_utime(k + 1, dt);
    sink.emit("ODOMETRY_I", utime_next, odometry_message(utime_next, 0, m));
    sink.emit("ODOMETRY_J", utime_next, odometry_message(utime_next, 1, m));
    if (m.has_range) {
      obsloc::range_t r{};
      r.utime = utime_next;
      r.from_robot = 0;
      r.to_robot = 1;
      r.range = m.range;
      sink.emit("RANGE", utime_next, r);
    }
    MeasurementTimes measured;  // a delay fault holds them back
    measured.velocities = step_utime(m.velocities_step, dt);
    measured.range = step_utime(m.range_step, dt);
    const std::optional<double> range = m.has_range ? std::optional<double>(m.range) : std::nullopt;
    record(k + 1, estimator.advance(utime_next, m.velocities, m.height_j - m.height_i, range,
                                    measured, u));
  }
  sink.finish();

  result.metrics = compute_metrics(times, errors, cfg.metrics);
  result.solver_failures = status.solver_failures;
  result.estimator_restarts = estimator.restarts();
  result.iterations_mean = steps > 0 ? iterations_sum / steps : 0.0;
  if (!solve_ms.empty()) {
    result.solve_ms = SolveStats{percentile(solve_ms, 0.5), percentile(solve_ms, 0.99),
                                 *std::max_element(solve_ms.begin(), solve_ms.end())};
  }
  if (task.active()) {
    if (track_n[0] > 0) result.tracking_rmse_before = std::sqrt(track_sq[0] / track_n[0]);
    if (track_n[1] > 0) result.tracking_rmse_after = std::sqrt(track_sq[1] / track_n[1]);
  }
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
