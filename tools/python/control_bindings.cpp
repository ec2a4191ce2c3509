// The Python module's controllers (the base class a Python controller subclasses, the NMPC,
// the random baseline) and run_trial, which releases the GIL for the whole closed loop; a
// controller written in Python takes it back for its command() alone.
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <nanobind/trampoline.h>

#include "bindings.hpp"
#include "obsloc/app/controller_factory.hpp"
#include "obsloc/app/trial.hpp"
#include "obsloc/app/trial_series.hpp"
#include "obsloc/control/controller.hpp"
#include "obsloc/control/nmpc.hpp"
#include "obsloc/control/task.hpp"

namespace obsloc::python {

// run_trial's `controller` argument (its type in the stubs).
struct ControllerArg {
  nb::handle value;
};

}  // namespace obsloc::python

namespace nanobind::detail {
template <>
struct type_caster<obsloc::python::ControllerArg> {
  NB_TYPE_CASTER(obsloc::python::ControllerArg, const_name("str | Controller"))
  bool from_python(handle src, uint32_t, cleanup_list*) noexcept {
    value.value = src;  // run() checks it
    return true;
  }
  static handle from_cpp(const obsloc::python::ControllerArg& v, rv_policy, cleanup_list*) noexcept {
    return v.value.inc_ref();
  }
};
}  // namespace nanobind::detail

namespace obsloc::python {
namespace {

using namespace nb::literals;

std::string class_name(nb::handle h) { return nb::cast<std::string>(nb::str(h.type().attr("__name__"))); }

// u = [vix, viy, ri, vjx, vjy, rj] from what a Python command() returned (an array or a
// sequence of 6 numbers), finite.
Input command_from(nb::handle u_obj, const std::string& who, double t) {
  Input u;
  bool ok = nb::try_cast(u_obj, u);
  if (!ok && !u_obj.is_none()) {
    try {
      ok = nb::try_cast(nb::module_::import_("numpy").attr("asarray")(u_obj, "dtype"_a = "float64"), u);
    } catch (const nb::python_error&) {
      ok = false;
    }
  }
  if (!ok) {
    throw nb::type_error((who + ".command returned " + nb::cast<std::string>(nb::repr(u_obj)) +
                          ": expected u, 6 numbers [v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j], or "
                          "(u, ControllerStatus)")
                             .c_str());
  }
  if (!u.allFinite()) {
    throw nb::value_error((who + ".command returned a non-finite u at t = " + std::to_string(t) +
                           " s: " + nb::cast<std::string>(nb::repr(u_obj)))
                              .c_str());
  }
  return u;
}

// The base of a controller written in Python: name() and command() are the subclass's
// (nanobind's trampoline), called with the GIL held, which the ticket takes for the call.
class PyController : public Controller {
 public:
  NB_TRAMPOLINE(Controller);

  std::string name() const override {
    constexpr std::uint64_t hash = nb::detail::str_hash("name");
    nb::detail::ticket ticket(nb_trampoline, "name", hash, false);
    if (ticket.key.is_valid()) {
      nb::object n = nb_trampoline.base().attr(ticket.key);
      if (PyCallable_Check(n.ptr())) n = n();
      return nb::cast<std::string>(n);
    }
    nb::gil_scoped_acquire gil;
    return class_name(nb_trampoline.base());
  }

  Input command(const ControllerInput& in, ControllerStatus& status) override {
    constexpr std::uint64_t hash = nb::detail::str_hash("command");
    nb::detail::ticket ticket(nb_trampoline, "command", hash, false);
    if (!ticket.key.is_valid()) {
      nb::gil_scoped_acquire gil;
      throw nb::type_error((class_name(nb_trampoline.base()) +
                            " does not define command(estimate, covariance, t)")
                               .c_str());
    }
    const nb::object out = nb_trampoline.base().attr(ticket.key)(
        State(in.estimate), Covariance(in.covariance), in.t);
    nb::handle u_obj = out, status_obj;
    if (nb::isinstance<nb::tuple>(out) && nb::len(out) == 2) {
      u_obj = out[0];
      status_obj = out[1];
    }
    const Input u = command_from(u_obj, class_name(nb_trampoline.base()), in.t);
    if (status_obj.is_valid() && !status_obj.is_none()) {
      if (!nb::isinstance<ControllerStatus>(status_obj)) {
        throw nb::type_error((class_name(nb_trampoline.base()) +
                              ".command returned (u, " + class_name(status_obj) +
                              "): the second value must be an obsloc.ControllerStatus or None")
                                 .c_str());
      }
      status = nb::cast<const ControllerStatus&>(status_obj);
    } else {
      status = ControllerStatus{};
    }
    return u;
  }
};

// A C++ controller with what a call from Python needs besides the estimate: the step
// length (the step index from t) and the configured task (J_C, eq. 11).
class ConfiguredController : public Controller {
 public:
  ConfiguredController(const std::string& kind, const Config& config, std::uint64_t seed)
      : inner_(make_controller(kind, config, seed)), task_(config.task), dt_(config.trial.dt) {}
  std::string name() const override { return inner_->name(); }
  Input command(const ControllerInput& in, ControllerStatus& status) override {
    return inner_->command(in, status);
  }
  std::pair<Input, ControllerStatus> command_at(const State& x, const Covariance& P, double t) {
    ControllerInput in;
    in.step = std::llround(t / dt_);
    in.t = t;
    in.estimate = x;
    in.covariance = P;
    in.task = task_.active() ? &task_ : nullptr;
    ControllerStatus status;
    const Input u = inner_->command(in, status);
    return {u, status};
  }

 protected:
  std::unique_ptr<Controller> inner_;
  Task task_;
  double dt_;
};

class PyNmpcController final : public ConfiguredController {
 public:
  explicit PyNmpcController(const Config& config) : ConfiguredController("nmpc", config, 0) {}
  const NmpcController& nmpc() const { return static_cast<const NmpcController&>(*inner_); }
};

class PyRandomController final : public ConfiguredController {
 public:
  PyRandomController(const Config& config, std::uint64_t seed)
      : ConfiguredController("random", config, seed) {}
};

template <class C, class Class>
void bind_command(Class& cls, const char* doc) {
  cls.def(
      "command",
      [](C& c, const ArrayLike<State>& estimate, const ArrayLike<Covariance>& covariance, double t) {
        if (!estimate.value.allFinite() || !covariance.value.allFinite() || !std::isfinite(t) || t < 0.0) {
          throw nb::value_error("command: estimate, covariance and t must be finite, t >= 0");
        }
        std::pair<Input, ControllerStatus> out;
        {
          nb::gil_scoped_release release;
          out = c.command_at(estimate, covariance, t);
        }
        return out;
      },
      "estimate"_a, "covariance"_a, "t"_a, doc);
}

// A trial's per-step values and metrics; the arrays are read-only views of the C++ vectors.
struct TrialRun {
  TrialSeries series;
  nb::dict metrics;
  std::string controller;
  std::uint64_t seed = 0;
};

using Array = nb::ndarray<nb::numpy, const double>;

template <class Matrix>
Array rows(const std::vector<Matrix>& v) {
  const double* data = v.empty() ? nullptr : v.front().data();
  return Array(data, {v.size(), static_cast<std::size_t>(Matrix::RowsAtCompileTime)}, nb::handle());
}
Array column(const std::vector<double>& v) { return Array(v.data(), {v.size()}, nb::handle()); }
Array matrices(const std::vector<Covariance>& v) {  // Eigen's column-major 3 x 3 blocks
  const double* data = v.empty() ? nullptr : v.front().data();
  return Array(data, {v.size(), 3, 3}, nb::handle(), {9, 1, 3});
}

TrialRun run(const ConfigArg& config, const ControllerArg& controller_arg, std::uint64_t seed,
             std::optional<double> relative_yaw, int trial_index) {
  const nb::handle controller = controller_arg.value;
  const LoadedConfig cfg = to_config(config);
  if (cfg.config.sim.robots != 2) {
    throw nb::value_error(("run_trial flies the pair: sim.robots is " +
                           std::to_string(cfg.config.sim.robots) + ", the swarm is not bound")
                              .c_str());
  }
  if (relative_yaw && !std::isfinite(*relative_yaw)) {
    throw nb::value_error("relative_yaw must be finite");
  }
  TrialSpec spec;
  spec.seed = seed;
  spec.trial_index = trial_index;
  spec.relative_yaw = relative_yaw;
  TrialRun out;
  TrialHooks hooks;
  hooks.series = &out.series;
  if (nb::isinstance<nb::str>(controller)) {
    spec.controller = nb::cast<std::string>(controller);
    if (spec.controller != "random" && spec.controller != "nmpc") {
      throw nb::value_error(("unknown controller '" + spec.controller +
                             "' (expected 'random', 'nmpc' or an obsloc.Controller)")
                                .c_str());
    }
  } else if (nb::isinstance<Controller>(controller)) {
    const nb::handle base = nb::type<Controller>();
    if (controller.type().attr("command").is(base.attr("command"))) {
      throw nb::type_error((class_name(controller) +
                            " does not define command(estimate, covariance, t)")
                               .c_str());
    }
    hooks.controller = nb::cast<Controller*>(controller);
  } else {
    throw nb::type_error(("controller must be 'random', 'nmpc' or an obsloc.Controller, got " +
                          class_name(controller))
                             .c_str());
  }
  TrialResult result;
  {
    nb::gil_scoped_release release;  // a Python controller takes it back in its command()
    result = run_trial(cfg, spec, hooks);
  }
  out.metrics = nb::borrow<nb::dict>(nb::module_::import_("json").attr("loads")(to_json(result).dump()));
  out.controller = result.controller;
  out.seed = seed;
  return out;
}

}  // namespace

void bind_control(nb::module_& m) {
  nb::class_<ControllerStatus>(m, "ControllerStatus",
                               "What a controller reports about one step (CONTROLLER_STATUS).")
      .def(nb::init<>())
      .def_rw("solve_ms", &ControllerStatus::solve_ms)
      .def_rw("iterations", &ControllerStatus::iterations)
      .def_rw("cost", &ControllerStatus::cost, "J = J_O + J_C + J_U (eq. 9) at the plan")
      .def_rw("cost_observability", &ControllerStatus::cost_observability, "J_O (eq. 10)")
      .def_rw("f_O", &ControllerStatus::f_O, "eq. 6 at the estimate and the applied input")
      .def_rw("termination", &ControllerStatus::termination)
      .def_rw("fallback", &ControllerStatus::fallback, "the shifted plan was flown")
      .def_rw("solver_failures", &ControllerStatus::solver_failures, "cumulative")
      .def_rw("max_violation_dynamics", &ControllerStatus::max_violation_dynamics, "8b")
      .def_rw("max_violation_d_safe", &ControllerStatus::max_violation_d_safe, "8d")
      .def_rw("max_violation_position", &ControllerStatus::max_violation_position, "8f")
      .def("__repr__", [](const ControllerStatus& s) {
        return "ControllerStatus(f_O=" + std::to_string(s.f_O) + ", solve_ms=" +
               std::to_string(s.solve_ms) + ", termination='" + s.termination + "')";
      });

  nb::class_<Controller, PyController>(
      m, "Controller",
      "The velocity controller interface. Subclass it in Python (call super().__init__()) and\n"
      "define command(self, estimate, covariance, t) returning u = [v_i^x, v_i^y, r_i, v_j^x,\n"
      "v_j^y, r_j] (6 numbers) or (u, ControllerStatus); name() defaults to the class name.\n"
      "run_trial calls it once a control step with the GIL held.")
      .def(nb::init<>())
      .def("name", &Controller::name, "The name logged and reported for this controller.")
      .def(
          "command",
          [](Controller&, nb::handle, nb::handle, double) -> nb::object {
            throw nb::type_error("Controller.command: a subclass defines command(estimate, covariance, t)");
          },
          nb::sig("def command(self, estimate: NDArray[numpy.float64], covariance: "
                  "NDArray[numpy.float64], t: float) -> numpy.typing.ArrayLike | "
                  "tuple[numpy.typing.ArrayLike, ControllerStatus]"),
          "estimate"_a, "covariance"_a, "t"_a,
          "The command for the next step from the estimate (3,), its covariance (3, 3) and the\n"
          "time t (s).");

  auto nmpc = nb::class_<PyNmpcController, Controller>(
      m, "NmpcController",
      "The observability-maximizing NMPC (section 3): min J_O + J_C + J_U (eq. 9-12) under\n"
      "8b-8f, one Levenberg-Marquardt iteration of Ceres a step, warm-started from its last\n"
      "plan (so one instance flies one trial; run_trial(config, 'nmpc', seed) makes its own).");
  nmpc.def(
          "__init__",
          [](PyNmpcController* self, const ConfigArg& config) {
            new (self) PyNmpcController(to_config(config).config);
          },
          "config"_a = nb::none(), "`nmpc:` and `task:` of the configuration; trial.dt apart.")
      .def_prop_ro(
          "planned_states",
          [](const PyNmpcController& c) { return c.nmpc().planned_states(); },
          "The current plan's states x_0..x_N (a list of (3,) arrays).")
      .def_prop_ro(
          "planned_inputs",
          [](const PyNmpcController& c) { return c.nmpc().planned_inputs(); },
          "The current plan's planar inputs u_0..u_{N-1} (a list of (4,) arrays).");
  bind_command<PyNmpcController>(
      nmpc,
      "One NMPC step at time t (s; the step index is t / trial.dt): (u, status). u is the\n"
      "plan's first input (yaw rates zero). Releases the GIL while it solves.");

  auto random = nb::class_<PyRandomController, Controller>(
      m, "RandomController",
      "The random-motion baseline of ref. [16]: piecewise-constant random velocities, reversed\n"
      "every other period (`random:` of the configuration).");
  random.def(
      "__init__",
      [](PyRandomController* self, const ConfigArg& config, std::uint64_t seed) {
        new (self) PyRandomController(to_config(config).config, seed);
      },
      "config"_a = nb::none(), "seed"_a = 1,
      "Draws from the controller stream of trial seed `seed` (as run_trial(config, 'random', seed)).");
  bind_command<PyRandomController>(random, "The command at time t (s): (u, status).");

  nb::class_<TrialRun>(
      m, "TrialRun",
      "One trial's per-step values (read-only NumPy views, no copies) and its metrics. N steps:\n"
      "t, truth, estimate, covariance have N + 1 rows (k = 0..N); command, f_O, solve_ms,\n"
      "measured_velocities, range, dh have N (what was commanded at step k and measured over\n"
      "it, fused at k + 1).")
      .def_ro("metrics", &TrialRun::metrics,
              "The `obsloc sim --json` object: t_conv, rmse_last5, converged, min_distance, ...")
      .def_ro("controller", &TrialRun::controller)
      .def_ro("seed", &TrialRun::seed)
      .def_prop_ro("t", [](const TrialRun& r) { return column(r.series.t); },
                   nb::rv_policy::reference_internal, "(N + 1,) s")
      .def_prop_ro("truth", [](const TrialRun& r) { return rows(r.series.truth); },
                   nb::rv_policy::reference_internal, "(N + 1, 3) the relative truth")
      .def_prop_ro("estimate", [](const TrialRun& r) { return rows(r.series.estimate); },
                   nb::rv_policy::reference_internal, "(N + 1, 3) the estimator's")
      .def_prop_ro("covariance", [](const TrialRun& r) { return matrices(r.series.covariance); },
                   nb::rv_policy::reference_internal, "(N + 1, 3, 3) its P")
      .def_prop_ro("command", [](const TrialRun& r) { return rows(r.series.command); },
                   nb::rv_policy::reference_internal, "(N, 6) u_k")
      .def_prop_ro("f_O", [](const TrialRun& r) { return column(r.series.f_O); },
                   nb::rv_policy::reference_internal, "(N,) eq. 6, as the controller reported it")
      .def_prop_ro("solve_ms", [](const TrialRun& r) { return column(r.series.solve_ms); },
                   nb::rv_policy::reference_internal, "(N,) the NMPC's solve times (ms)")
      .def_prop_ro("measured_velocities",
                   [](const TrialRun& r) { return rows(r.series.measured_velocities); },
                   nb::rv_policy::reference_internal, "(N, 6) odometry arriving at k + 1")
      .def_prop_ro("range", [](const TrialRun& r) { return column(r.series.range); },
                   nb::rv_policy::reference_internal, "(N,) m, the range at k + 1, NaN if none")
      .def_prop_ro("dh", [](const TrialRun& r) { return column(r.series.dh); },
                   nb::rv_policy::reference_internal, "(N,) m, h_j - h_i at k + 1")
      .def("__repr__", [](const TrialRun& r) {
        return "TrialRun(controller='" + r.controller + "', seed=" + std::to_string(r.seed) +
               ", steps=" + std::to_string(r.series.command.size()) + ")";
      });

  m.def("run_trial", &run, "config"_a = nb::none(), "controller"_a = "random", "seed"_a = 1,
        nb::kw_only(), "relative_yaw"_a = nb::none(), "trial_index"_a = -1,
        "One closed-loop trial in memory (no log, nothing written), as `obsloc sim` runs it:\n"
        "simulator -> EKF bank -> controller -> commands, for trial.duration. controller:\n"
        "'random', 'nmpc' or an obsloc.Controller (one written in Python flies here; a C++ one\n"
        "keeps its state, so pass a new one per trial). relative_yaw: the paper's example\n"
        "start (robot i's yaw 0, robot j's this). The GIL is released for the trial (a Python\n"
        "controller takes it for its command() alone), so trials in threads run in parallel.\n"
        "Raises ConfigError (a ValueError) naming the key and value of a bad config.");
}

}  // namespace obsloc::python
