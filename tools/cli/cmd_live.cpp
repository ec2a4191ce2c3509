// `obsloc live`: the simulator, estimator and controller nodes (and lcm-logger) as child
// processes of this one, started in order and stopped cleanly.
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <thread>

#include "live_commands.hpp"
#include "live_util.hpp"
#include "self_exe.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/io/channels.hpp"
#include "obsloc/io/flight_log.hpp"
#include "obsloc/app/replay.hpp"
#include "obsloc/app/swarm_replay.hpp"
#include "obsloc/io/swarm_flight_log.hpp"
#include "obsloc/app/trial.hpp"

#ifndef OBSLOC_LCM_LOGGER
#define OBSLOC_LCM_LOGGER "lcm-logger"
#endif

namespace obsloc::tools {
namespace {

using Clock = std::chrono::steady_clock;

struct Child {
  std::string name;
  pid_t pid = -1;
  bool running = false;
  int status = 0;
  bool signalled_by_us = false;
  bool reported = false;
};

bool executable(const std::string& path) { return access(path.c_str(), X_OK) == 0; }

std::string find_logger(const std::string& option) {
  if (!option.empty()) return option;
  if (const char* env = std::getenv("OBSLOC_LCM_LOGGER"); env && *env) return env;
  return OBSLOC_LCM_LOGGER;
}

Child spawn(const std::string& name, const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork failed: {}", std::strerror(errno)));
  if (pid == 0) {
    setpgid(0, 0);                    // our own group: a terminal's Ctrl-C reaches only `live`,
    prctl(PR_SET_PDEATHSIG, SIGTERM); // which stops the nodes in order; and if it dies, so do they
    if (getppid() != parent) _exit(127);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    if (args[0].find('/') != std::string::npos) execv(argv[0], argv.data());
    else execvp(argv[0], argv.data());
    const std::string msg = fmt::format("obsloc live: cannot start {}: {}\n", args[0], std::strerror(errno));
    if (write(2, msg.data(), msg.size()) < 0) {
    }
    _exit(127);
  }
  setpgid(pid, pid);  // also here: no race with a signal sent to the group right away
  Child c;
  c.name = name;
  c.pid = pid;
  c.running = true;
  return c;
}

// Reaps whatever has exited.
void reap(std::vector<Child>& children) {
  for (auto& c : children) {
    if (!c.running) continue;
    int status = 0;
    const pid_t r = waitpid(c.pid, &status, WNOHANG);
    if (r == c.pid) {
      c.running = false;
      c.status = status;
    }
  }
}

// Signals the child's process group (a wrapper script and what it runs).
void signal_child(Child& c, int sig) {
  if (c.running) {
    c.signalled_by_us = true;
    if (kill(-c.pid, sig) != 0) kill(c.pid, sig);
  }
}

// Waits until `c` exits or `timeout` passes; then SIGKILL.
void wait_child(std::vector<Child>& all, Child& c, double timeout_s) {
  const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (c.running && Clock::now() < until) {
    reap(all);
    if (c.running) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (c.running) {
    log_line(fmt::format("obsloc live: {} did not stop; killing it", c.name));
    if (kill(-c.pid, SIGKILL) != 0) kill(c.pid, SIGKILL);
    waitpid(c.pid, &c.status, 0);
    c.running = false;
  }
}

bool child_ok(const Child& c) {
  if (WIFEXITED(c.status)) return WEXITSTATUS(c.status) == 0;
  if (WIFSIGNALED(c.status)) {
    const int sig = WTERMSIG(c.status);
    return c.signalled_by_us && (sig == SIGTERM || sig == SIGINT);
  }
  return false;
}

std::string describe(const Child& c) {
  if (WIFEXITED(c.status)) return fmt::format("exit {}", WEXITSTATUS(c.status));
  if (WIFSIGNALED(c.status)) return fmt::format("signal {}", WTERMSIG(c.status));
  return "?";
}

// The pair's recording: every channel's message count, the final estimate's error and the
// metrics of `obsloc sim --json`.
void summarize_pair_log(const std::string& path, const Config& cfg, nlohmann::ordered_json& summary) {
  const FlightLog log = read_lcm_flight_log(path);
  std::map<std::string, long> channels;
  for (const char* ch : {"ODOMETRY_I", "ODOMETRY_J", "RANGE", "GROUND_TRUTH"}) channels[ch] = 0;
  for (const auto& s : log.samples) {
    if (s.odometry[0].any()) ++channels["ODOMETRY_I"];
    if (s.odometry[1].any()) ++channels["ODOMETRY_J"];
    if (s.range) ++channels["RANGE"];
    if (s.truth) ++channels["GROUND_TRUTH"];
  }
  channels["RELATIVE_ESTIMATE"] = static_cast<long>(log.estimates.size());
  channels["VELOCITY_COMMAND"] = static_cast<long>(log.commands.size());
  channels["CONTROLLER_STATUS"] = static_cast<long>(log.statuses.size());
  channels["FORMATION_REFERENCE"] = static_cast<long>(log.references.size());
  channels["TRIAL_META"] = log.meta ? 1 : 0;
  summary["log_channels"] = channels;
  summary["log_input"] = log.stats.to_json();
  // The final estimate against the truth at its time.
  std::map<std::int64_t, const TruthSample*> truth;
  for (const auto& s : log.samples)
    if (s.truth) truth[s.utime] = &*s.truth;
  for (auto it = log.estimates.rbegin(); it != log.estimates.rend(); ++it) {
    const auto t = truth.find(it->utime);
    if (t == truth.end()) continue;
    const State& x = t->second->relative;
    summary["final"] = {{"t", static_cast<double>(it->utime) / 1e6},
                        {"position_error", std::hypot(it->x[0] - x[0], it->x[1] - x[1])},
                        {"yaw_error", std::abs(wrap_angle(it->x[2] - x[2]))}};
    break;
  }
  const auto result = evaluate_estimates(log, log.estimates, cfg);
  summary["metrics"] = result ? to_json(*result) : nlohmann::ordered_json(nullptr);
}

// A swarm's recording: the message count of every channel (odometry per robot), each
// follower's final error (the worst in "final") and the metrics of `obsloc sim --robots M --json`.
void summarize_swarm_log(const std::string& path, const Config& cfg, nlohmann::ordered_json& summary) {
  const SwarmFlightLog log = read_swarm_lcm_log(path);
  std::map<std::string, long> channels;
  for (int r = 0; r < log.robots; ++r) channels[channel::odometry(r)] = 0;
  channels["RANGE"] = 0;
  channels["SWARM_GROUND_TRUTH"] = 0;
  for (const auto& s : log.samples) {
    for (int r = 0; r < log.robots; ++r)
      if (s.odometry[static_cast<std::size_t>(r)]) ++channels[channel::odometry(r)];
    channels["RANGE"] += static_cast<long>(s.ranges.size());
    if (s.truth) ++channels["SWARM_GROUND_TRUTH"];
  }
  channels["SWARM_ESTIMATE"] = static_cast<long>(log.estimates.size());
  for (const char* ch : {"SWARM_COMMAND", "CONTROLLER_STATUS"}) {
    const auto it = log.stats.other_channels.find(ch);
    channels[ch] = it == log.stats.other_channels.end() ? 0 : it->second;
  }
  channels["TRIAL_META"] = log.meta ? 1 : 0;
  summary["log_channels"] = channels;
  summary["log_robots"] = log.robots;
  summary["log_input"] = log.stats.to_json();
  std::map<std::int64_t, const SwarmTruthRecord*> truth;
  for (const auto& s : log.samples)
    if (s.truth) truth[s.utime] = &*s.truth;
  for (auto it = log.estimates.rbegin(); it != log.estimates.rend(); ++it) {
    const auto t = truth.find(it->utime);
    if (t == truth.end() || it->followers.size() != t->second->relative.size()) continue;
    nlohmann::ordered_json followers = nlohmann::ordered_json::object();
    double worst_position = 0.0, worst_yaw = 0.0;
    for (std::size_t k = 0; k < it->followers.size(); ++k) {
      const State& e = it->followers[k].x;
      const State& x = t->second->relative[k];
      const double p = std::hypot(e[0] - x[0], e[1] - x[1]);
      const double y = std::abs(wrap_angle(e[2] - x[2]));
      followers[std::to_string(it->followers[k].robot)] = {{"position_error", p}, {"yaw_error", y}};
      worst_position = std::max(worst_position, p);
      worst_yaw = std::max(worst_yaw, y);
    }
    summary["final"] = {{"t", static_cast<double>(it->utime) / 1e6},
                        {"position_error", worst_position},
                        {"yaw_error", worst_yaw},
                        {"followers", followers}};
    break;
  }
  const auto result = evaluate_swarm_estimates(log, cfg);
  summary["metrics"] = result ? to_json(*result) : nlohmann::ordered_json(nullptr);
}

void sleep_unless_stopped(double s) {
  const auto until = Clock::now() + std::chrono::duration<double>(s);
  while (!stop_requested() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

}  // namespace

int run_live(const LiveCmdOptions& o) {
  install_stop_handlers();
  const LoadedConfig cfg = load_node_config(o.common);  // validates before anything starts
  const bool swarm = cfg.config.sim.robots > 2;
  if (swarm && o.relative_yaw) {
    log_line("obsloc: --relative-yaw is the pair's example; sim.robots > 2 is a swarm");
    return 2;
  }
  if (swarm && cfg.config.sim.faults.any()) {
    log_line("obsloc: sim.robots > 2: sensor faults are the pair's only");
    return 2;
  }
  const double duration = o.common.duration ? *o.common.duration : cfg.config.trial.duration;
  const std::string exe = self_exe();

  std::vector<std::string> common = {"--lcm", o.common.lcm_url};
  if (o.common.config) common.insert(common.end(), {"--config", *o.common.config});
  if (o.common.swarm.robots) common.insert(common.end(), {"--robots", std::to_string(*o.common.swarm.robots)});
  if (!o.common.swarm.range_pairs.empty()) common.insert(common.end(), {"--range-pairs", o.common.swarm.range_pairs});
  if (!o.common.swarm.estimator.empty()) common.insert(common.end(), {"--swarm-estimator", o.common.swarm.estimator});
  auto with = [&](std::vector<std::string> a, std::vector<std::string> extra) {
    a.insert(a.end(), common.begin(), common.end());
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const std::string dur = fmt::format("{}", duration);
  std::vector<std::string> scen;
  if (!o.common.scenario.empty()) scen = {"--scenario", o.common.scenario};
  const std::string seed = fmt::format("{}", o.common.seed);

  std::vector<Child> children;
  children.reserve(4);
  const bool logging = !o.log.empty();
  if (logging) {
    const std::string logger = find_logger(o.logger);
    if (logger.find('/') != std::string::npos && !executable(logger)) {
      throw std::runtime_error(fmt::format(
          "lcm-logger not found at '{}' (set --logger or OBSLOC_LCM_LOGGER)", logger));
    }
    std::remove(o.log.c_str());
    children.push_back(spawn("lcm-logger", {logger, "--force", "--quiet",
                                            "--lcm-url=" + o.common.lcm_url, o.log}));
    // The logger is up when it has created its file.
    const auto until = Clock::now() + std::chrono::seconds(10);
    struct stat st {};
    while (Clock::now() < until && stat(o.log.c_str(), &st) != 0 && !stop_requested()) {
      reap(children);
      if (!children[0].running) throw std::runtime_error("lcm-logger exited at start");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (stat(o.log.c_str(), &st) != 0) throw std::runtime_error("lcm-logger did not create " + o.log);
  }
  std::vector<std::string> est_args =
      with({exe, "node", "estimator"},
           {"--range-wait-ms", fmt::format("{}", o.range_wait_ms), "--odometry-wait-ms",
            fmt::format("{}", std::max(20.0, o.range_wait_ms))});
  std::vector<std::string> ctl_args =
      with({exe, "node", "controller"}, {"--controller", o.controller, "--seed", seed,
                                         "--estimate-timeout", fmt::format("{}", o.estimate_timeout)});
  ctl_args.insert(ctl_args.end(), scen.begin(), scen.end());
  if (duration > 0.0) {
    est_args.insert(est_args.end(), {"--duration", dur});
    ctl_args.insert(ctl_args.end(), {"--duration", dur});
  }
  children.push_back(spawn("estimator", est_args));
  children.push_back(spawn("controller", ctl_args));
  sleep_unless_stopped(0.3);  // let them subscribe before the first message

  std::vector<std::string> sim_args =
      with({exe, "node", "sim"}, {"--seed", seed, "--duration", dur, "--speed",
                                  fmt::format("{}", o.speed), "--meta-controller", o.controller});
  sim_args.insert(sim_args.end(), scen.begin(), scen.end());
  if (o.lockstep) sim_args.push_back("--lockstep");
  if (o.relative_yaw) sim_args.insert(sim_args.end(), {"--relative-yaw", fmt::format("{}", *o.relative_yaw)});
  const auto wall0 = Clock::now();
  if (!stop_requested()) children.push_back(spawn("sim", sim_args));
  Child* sim = children.back().name == "sim" ? &children.back() : nullptr;

  auto find = [&](const std::string& n) -> Child* {
    for (auto& c : children)
      if (c.name == n) return &c;
    return nullptr;
  };
  // Run until the simulator ends (its duration) or a stop is requested.
  while (sim && sim->running && !stop_requested()) {
    reap(children);
    for (auto& c : children) {
      if (!c.running && !c.reported && c.name != "sim" && !child_ok(c)) {
        log_line(fmt::format("obsloc live: {} ended early ({})", c.name, describe(c)));
        c.reported = true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const bool interrupted = stop_requested();
  if (sim && sim->running) {
    signal_child(*sim, SIGTERM);
    wait_child(children, *sim, 5.0);
  }
  // The estimator and controller end by themselves at the duration; give the last messages
  // a moment, then stop whatever still runs.
  for (const char* n : {"estimator", "controller"}) {
    Child* c = find(n);
    if (!c) continue;
    if (!interrupted) {
      const auto until = Clock::now() + std::chrono::milliseconds(500);
      while (c->running && Clock::now() < until) {
        reap(children);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    signal_child(*c, SIGTERM);
    wait_child(children, *c, 5.0);
  }
  if (Child* logger = find("lcm-logger")) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last messages in flight
    signal_child(*logger, SIGINT);
    wait_child(children, *logger, 10.0);
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();

  bool ok = true;
  nlohmann::ordered_json summary;
  summary["node"] = "live";
  summary["controller"] = o.controller;
  if (swarm) summary["robots"] = cfg.config.sim.robots;
  summary["duration_s"] = duration;
  summary["speed"] = o.speed;
  summary["wall_s"] = wall_s;
  summary["interrupted"] = interrupted;
  nlohmann::ordered_json exits = nlohmann::ordered_json::object();
  nlohmann::ordered_json pids = nlohmann::ordered_json::object();
  for (const auto& c : children) {
    exits[c.name] = describe(c);
    pids[c.name] = c.pid;
    if (!child_ok(c)) {
      ok = false;
      log_line(fmt::format("obsloc live: {} failed ({})", c.name, describe(c)));
    }
  }
  summary["exits"] = exits;
  summary["pids"] = pids;
  if (logging) {
    summary["log"] = o.log;
    try {
      if (swarm) summarize_swarm_log(o.log, cfg.config, summary);
      else summarize_pair_log(o.log, cfg.config, summary);
    } catch (const std::exception& e) {
      ok = false;
      log_line(fmt::format("obsloc live: cannot read the log: {}", e.what()));
      summary["log_error"] = e.what();
    }
  }
  print_json_line(summary);
  if (summary.contains("final")) {
    log_line(fmt::format("obsloc live: final position error {:.3f} m, yaw error {:.3f} rad at t = {:.2f} s",
                         summary["final"]["position_error"].get<double>(),
                         summary["final"]["yaw_error"].get<double>(),
                         summary["final"]["t"].get<double>()));
  }
  return ok ? 0 : 1;
}

}  // namespace obsloc::tools
