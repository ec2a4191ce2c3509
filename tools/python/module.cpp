// The Python module `obsloc`: the configuration, the model (eq. 1-3, 5, 6) and the estimators
// (EKF, bank; eq. 3-4). The controllers and run_trial: control_bindings.cpp.
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "bindings.hpp"
#include "obsloc/app/run_meta.hpp"
#include "obsloc/estimation/bearing_measurement.hpp"
#include "obsloc/estimation/ekf.hpp"
#include "obsloc/estimation/ekf_bank.hpp"
#include "obsloc/estimation/range_measurement.hpp"
#include "obsloc/io/config.hpp"
#include "obsloc/model/angles.hpp"
#include "obsloc/model/observability.hpp"
#include "obsloc/model/range_model.hpp"
#include "obsloc/model/relative_model.hpp"

namespace obsloc::python {
namespace {

using namespace nb::literals;

bool plain_name(const std::string& s) {
  if (s.empty()) return false;
  for (const char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return true;
}

// One value of a config dict as YAML (flow style for lists); `path` names it in errors.
std::string yaml_scalar(nb::handle v, const std::string& path) {
  if (nb::hasattr(v, "tolist") && !nb::isinstance<nb::str>(v)) {  // numpy arrays and scalars
    return yaml_scalar(v.attr("tolist")(), path);
  }
  if (v.is_none()) return "null";
  if (nb::isinstance<nb::bool_>(v)) return nb::cast<bool>(v) ? "true" : "false";
  if (nb::isinstance<nb::int_>(v)) return nb::cast<std::string>(nb::str(v));
  if (nb::isinstance<nb::float_>(v)) {
    const double d = nb::cast<double>(v);
    if (std::isnan(d)) return ".nan";
    if (std::isinf(d)) return d > 0 ? ".inf" : "-.inf";
    return nb::cast<std::string>(nb::repr(v));  // the shortest text that reads back as d
  }
  if (nb::isinstance<nb::str>(v)) {  // double-quoted: JSON's escapes are YAML's
    return nb::cast<std::string>(nb::module_::import_("json").attr("dumps")(v));
  }
  if (nb::isinstance<nb::list>(v) || nb::isinstance<nb::tuple>(v)) {
    std::string out = "[";
    std::size_t i = 0;
    for (nb::handle e : v) {
      if (i > 0) out += ", ";
      out += yaml_scalar(e, path + "[" + std::to_string(i++) + "]");
    }
    return out + "]";
  }
  throw nb::type_error(("config key '" + path + "': a " +
                        nb::cast<std::string>(nb::str(v.type().attr("__name__"))) +
                        " is not a config value (numbers, strings, booleans, lists of numbers)")
                           .c_str());
}

// A config dict as block YAML, one key a line, for io's loader.
void emit_yaml(std::string& out, nb::dict d, int indent, const std::string& prefix) {
  for (auto [k, v] : d) {
    if (!nb::isinstance<nb::str>(k)) {
      throw nb::type_error(("config: a key must be a string, got " +
                            nb::cast<std::string>(nb::repr(k)) +
                            (prefix.empty() ? std::string() : " under '" + prefix + "'"))
                               .c_str());
    }
    const std::string key = nb::cast<std::string>(k);
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    out.append(static_cast<std::size_t>(indent), ' ');
    out += plain_name(key) ? key : nb::cast<std::string>(nb::module_::import_("json").attr("dumps")(k));
    out += ":";
    if (nb::isinstance<nb::dict>(v)) {
      if (nb::len(v) == 0) {
        out += " {}\n";
      } else {
        out += "\n";
        emit_yaml(out, nb::borrow<nb::dict>(v), indent + 2, path);
      }
    } else {
      out += " " + yaml_scalar(v, path) + "\n";
    }
  }
}

// Validation of the numbers handed in from Python.
void require_finite(double v, const char* what) {
  if (!std::isfinite(v)) {
    throw nb::value_error((std::string(what) + " must be finite, got " + std::to_string(v)).c_str());
  }
}
template <class Matrix>
void require_finite(const Matrix& v, const char* what) {
  if (!v.allFinite()) throw nb::value_error((std::string(what) + " must be finite").c_str());
}
void require_positive(double v, const char* what) {
  require_finite(v, what);
  if (v <= 0.0) {
    throw nb::value_error((std::string(what) + " must be > 0, got " + std::to_string(v)).c_str());
  }
}

Gate make_gate(bool gate, double chi2) {
  Gate g;
  g.on = gate;
  g.chi2 = chi2;
  return g;
}

// predict / update / state of the EKF and the bank.
template <class Filter, class Class>
void bind_filter_steps(Class& cls) {
  cls.def(
         "predict",
         [](Filter& f, const ArrayLike<Input>& u_measured, double dt) {
           require_finite(u_measured.value, "u_measured");
           require_positive(dt, "dt");
           f.predict(u_measured, dt);
         },
         "u_measured"_a, "dt"_a,
         "Eq. 3: x <- x + f(x, u) dt, P <- A P A^T + B Q B^T, with the measured inputs\n"
         "u = [v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j] held over dt (s).")
      .def(
          "update",
          [](Filter& f, const Measurement& z) {
            require_finite(z.value(), "measurement value");
            return f.update(z);
          },
          "measurement"_a,
          "Eq. 4 for one measurement (RangeMeasurement, BearingMeasurement): Joseph-form update;\n"
          "returns what was fused (used, gated, innovation, NIS).")
      .def(
          "update_range",
          [](Filter& f, double range, double dh) {
            require_positive(range, "range");
            require_finite(dh, "dh");
            return f.update(range_measurement(range, dh, f.ekf_params()));
          },
          "range"_a, "dh"_a = 0.0,
          "Eq. 4 for a range d (m) of eq. 2 with the configured noise and gate (ekf.range_std,\n"
          "ekf.gating); dh = h_j - h_i (m).")
      .def_prop_ro(
          "state", [](const Filter& f) { return State(f.state()); },
          "The estimate [x_ij, y_ij, psi_ij] (a copy).")
      .def_prop_ro(
          "covariance", [](const Filter& f) { return Covariance(f.covariance()); },
          "Its covariance P (3 x 3, a copy).");
}

// RelativeEkf and FilterBank with the configured EKF parameters at hand (update_range).
class Ekf : public RelativeEkf {
 public:
  using RelativeEkf::RelativeEkf;
  const EkfParams& ekf_params() const { return params(); }
};

class EkfBankFilter {  // FilterBank is final
 public:
  EkfBankFilter(const EstimatorParams& estimator, const EkfParams& ekf)
      : bank_(estimator, ekf), ekf_(ekf) {}
  void predict(const Input& u, double dt) { bank_.predict(u, dt); }
  MeasurementUpdate update(const Measurement& z) { return bank_.update(z); }
  const State& state() const { return bank_.state(); }
  const Covariance& covariance() const { return bank_.covariance(); }
  int hypotheses() const { return bank_.hypotheses(); }
  long restarts() const { return bank_.restarts(); }
  const std::vector<double>& log_weights() const { return bank_.log_weights(); }
  const EkfParams& ekf_params() const { return ekf_; }

 private:
  EkfBank bank_;
  EkfParams ekf_;
};

}  // namespace

LoadedConfig to_config(nb::handle config) {
  if (config.is_none()) return load_config_text(std::nullopt, "<default>");
  if (nb::isinstance<LoadedConfig>(config)) return nb::cast<const LoadedConfig&>(config);
  if (nb::isinstance<nb::str>(config)) {
    return load_config_text(nb::cast<std::string>(config), "<yaml>");
  }
  if (nb::isinstance<nb::dict>(config)) {
    std::string yaml;
    emit_yaml(yaml, nb::borrow<nb::dict>(config), 0, "");
    return load_config_text(yaml, "<dict>");
  }
  throw nb::type_error(("config must be None, an obsloc.Config, a dict or YAML text, got " +
                        nb::cast<std::string>(nb::str(config.type().attr("__name__"))))
                           .c_str());
}

}  // namespace obsloc::python

NB_MODULE(obsloc, m) {
  using namespace obsloc;
  using namespace obsloc::python;
  using namespace nb::literals;

  const char* const doc =
      "obsloc from Python: the relative model (eq. 1-3), f_O (eq. 6) and the observability\n"
      "matrix (eq. 5), the EKF and its bank (eq. 3-4), the NMPC (section 3) and the random\n"
      "baseline, and whole closed-loop trials (run_trial), also with a controller written in\n"
      "Python. Arrays are NumPy float64; states are [x_ij, y_ij, psi_ij], inputs\n"
      "[v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j], planar inputs [v_i^x, v_i^y, v_j^x, v_j^y].\n"
      "The LCM message types (obsloc.odometry_t, ...) are this package's too.";
  m.doc() = doc;
  m.attr("__version__") = obsloc_version();

  nb::exception<ConfigError>(m, "ConfigError", PyExc_ValueError);

  // The LCM message types (lcmtypes/*.lcm) are generated as a Python package named obsloc as
  // well: this module is that package too (its __path__ is the generated one, its names those
  // of the generated __init__.py), so that whichever is imported first, obsloc.odometry_t and
  // `import obsloc.trial_meta_t` work beside the bindings.
  {
    const char* env = std::getenv("OBSLOC_LCMTYPES_PYTHON");
    const std::string dir =
        (env != nullptr && *env != '\0' ? std::string(env) : std::string(OBSLOC_LCMTYPES_PYTHON_DIR)) +
        "/obsloc";
    nb::list path;
    path.append(dir);
    m.attr("__path__") = path;
    m.attr("__package__") = "obsloc";
    nb::dict modules = nb::module_::import_("sys").attr("modules");
    if (!modules.contains("obsloc")) modules["obsloc"] = m;  // for the relative imports below
    const nb::object init = nb::module_::import_("pathlib").attr("Path")(dir + "/__init__.py");
    if (nb::cast<bool>(init.attr("is_file")())) {
      const nb::module_ builtins = nb::module_::import_("builtins");
      builtins.attr("exec")(builtins.attr("compile")(init.attr("read_text")(), nb::str(init), "exec"),
                            m.attr("__dict__"));
    }
    m.doc() = doc;  // not the generated package's
  }

  // --- configuration -----------------------------------------------------------------------
  nb::class_<LoadedConfig>(m, "Config",
                           "A validated configuration: default.yaml with any subset overridden.")
      .def(
          "__init__",
          [](LoadedConfig* self, const ConfigArg& config) { new (self) LoadedConfig(to_config(config)); },
          "config"_a = nb::none(),
          "config: None (the default), a dict nested like default.yaml ({'ekf': {'range_std': 0.2}})\n"
          "or YAML text. Unknown keys, wrong types, non-finite and out-of-range values raise\n"
          "ConfigError naming the key and the value, with the CLI's messages.")
      .def_ro("yaml", &LoadedConfig::yaml, "Every value in effect, as YAML.")
      .def_prop_ro("dt", [](const LoadedConfig& c) { return c.config.trial.dt; }, "trial.dt (s)")
      .def_prop_ro("duration", [](const LoadedConfig& c) { return c.config.trial.duration; },
                   "trial.duration (s)")
      .def_prop_ro("steps", [](const LoadedConfig& c) { return c.config.trial.steps(); },
                   "Control steps of a trial: duration / dt.")
      .def("__repr__", [](const LoadedConfig& c) {
        return "obsloc.Config(dt=" + std::to_string(c.config.trial.dt) +
               ", duration=" + std::to_string(c.config.trial.duration) + ", scenario='" +
               c.config.task.scenario + "')";
      });
  m.def("default_config_yaml", &default_config_yaml,
        "The embedded default configuration (core/config/default.yaml), with its comments.");

  // --- model ---------------------------------------------------------------------------------
  m.def(
      "relative_dynamics",
      [](const ArrayLike<State>& x, const ArrayLike<Input>& u) -> State { return relative_dynamics<double>(x, u); },
      "x"_a, "u"_a, "Eq. 1: xdot = f(x, u) = [R(psi) v_j - v_i + r_i [y, -x], r_j - r_i].");
  m.def(
      "relative_dynamics_jacobians",
      [](const ArrayLike<State>& x, const ArrayLike<Input>& u) {
        return std::make_pair(Eigen::Matrix3d(relative_dynamics_jacobian_state(x, u)),
                              Eigen::Matrix<double, 3, 6>(relative_dynamics_jacobian_input(x, u)));
      },
      "x"_a, "u"_a, "Eq. 1's Jacobians (df/dx 3 x 3, df/du 3 x 6).");
  m.def(
      "predict_state",
      [](const ArrayLike<State>& x, const ArrayLike<Input>& u, double dt) -> State {
        require_positive(dt, "dt");
        return predict_state(x, u, dt);
      },
      "x"_a, "u"_a, "dt"_a, "Eq. 3: F(x, u) = x + f(x, u) dt (yaw not wrapped).");
  m.def(
      "prediction_jacobians",
      [](const ArrayLike<State>& x, const ArrayLike<Input>& u, double dt) {
        require_positive(dt, "dt");
        return std::make_pair(Eigen::Matrix3d(prediction_jacobian_state(x, u, dt)),
                              Eigen::Matrix<double, 3, 6>(prediction_jacobian_input(x, u, dt)));
      },
      "x"_a, "u"_a, "dt"_a, "Eq. 3's Jacobians A = dF/dx (3 x 3) and B = dF/du (3 x 6).");
  m.def(
      "range_model", [](const ArrayLike<State>& x, double dh) { return range_model<double>(x, dh); }, "x"_a,
      "dh"_a = 0.0, "Eq. 2: d = sqrt(x^2 + y^2 + dh^2), dh = h_j - h_i (m).");
  m.def(
      "range_jacobian",
      [](const ArrayLike<State>& x, double dh) -> Eigen::Vector3d { return range_jacobian(x, dh).transpose(); },
      "x"_a, "dh"_a = 0.0, "Eq. 2's H = dd/dx = [x/d, y/d, 0]; zero where d = 0.");
  m.def(
      "f_O", [](const ArrayLike<State>& x, const ArrayLike<PlanarInput>& v) { return f_O(x, v); }, "x"_a, "v"_a,
      "Eq. 6: f_O(x, u) = det O for h = (x^2 + y^2)/2, inputs held constant, yaw rates zero;\n"
      "v = [v_i^x, v_i^y, v_j^x, v_j^y].");
  m.def(
      "f_O_gradient",
      [](const ArrayLike<State>& x, const ArrayLike<PlanarInput>& v) {
        Eigen::Matrix<double, 1, 7> g;
        const double value = f_O(x, v, &g);
        return std::make_pair(value, Eigen::Matrix<double, 7, 1>(g.transpose()));
      },
      "x"_a, "v"_a,
      "Eq. 6 and its gradient with respect to z = [x, y, psi, v_i^x, v_i^y, v_j^x, v_j^y]:\n"
      "(f_O, df_O/dz).");
  m.def(
      "observability_matrix",
      [](const ArrayLike<State>& x, const ArrayLike<Input>& u, const std::string& measurement, double dh) {
        if (measurement == "range") return observability_matrix(Range{dh}, x, u);
        if (measurement == "half_squared_range") return observability_matrix(HalfSquaredRange{}, x, u);
        throw nb::value_error(("measurement must be 'range' or 'half_squared_range', got '" +
                               measurement + "'")
                                  .c_str());
      },
      "x"_a, "u"_a, "measurement"_a = "range", "dh"_a = 0.0,
      "Eq. 5: O = [grad L^0 h; grad L^1 h; grad L^2 h], Lie derivatives along eq. 1 with u\n"
      "held constant (nested Ceres jets). measurement 'range': h = d of eq. 2 (det O =\n"
      "f_O / d^3 at dh = 0); 'half_squared_range': h = (x^2 + y^2)/2 (det O = f_O).");
  m.def("wrap_angle", &wrap_angle, "a"_a, "An angle wrapped to [-pi, pi).");

  // --- estimation ----------------------------------------------------------------------------
  nb::class_<MeasurementUpdate>(m, "MeasurementUpdate", "What one eq. 4 update did.")
      .def_ro("used", &MeasurementUpdate::used, "The update was applied.")
      .def_ro("gated", &MeasurementUpdate::gated, "Rejected by the Mahalanobis gate.")
      .def_ro("innovation", &MeasurementUpdate::innovation, "z - h(x_prior)")
      .def_ro("innovation_variance", &MeasurementUpdate::innovation_variance, "S = H P H^T + R")
      .def_ro("nis", &MeasurementUpdate::nis, "innovation^2 / S")
      .def("__repr__", [](const MeasurementUpdate& u) {
        return "MeasurementUpdate(used=" + std::string(u.used ? "True" : "False") +
               ", gated=" + (u.gated ? "True" : "False") + ", innovation=" +
               std::to_string(u.innovation) + ", nis=" + std::to_string(u.nis) + ")";
      });

  nb::class_<Measurement>(m, "Measurement", "A scalar measurement as eq. 4 takes it.")
      .def_prop_ro("value", &Measurement::value, "z")
      .def_prop_ro("variance", &Measurement::variance, "R")
      .def(
          "predict", [](const Measurement& z, const ArrayLike<State>& x) { return z.predict(x); },
          "x"_a, "h(x)")
      .def(
          "jacobian",
          [](const Measurement& z, const ArrayLike<State>& x) -> Eigen::Vector3d {
            return z.jacobian(x).transpose();
          },
          "x"_a, "H = dh/dx at x");
  nb::class_<RangeMeasurement, Measurement>(m, "RangeMeasurement", "The range of eq. 2.")
      .def(
          "__init__",
          [](RangeMeasurement* self, double range, double dh, double stddev, bool gate,
             double gate_chi2) {
            require_positive(range, "range");
            require_finite(dh, "dh");
            require_positive(stddev, "stddev");
            new (self) RangeMeasurement(range, dh, stddev, make_gate(gate, gate_chi2));
          },
          "range"_a, "dh"_a, "stddev"_a, "gate"_a = false, "gate_chi2"_a = 10.83,
          "range d (m), dh = h_j - h_i (m), its noise std (m); gate: reject when NIS > gate_chi2.")
      .def_prop_ro("dh", &RangeMeasurement::dh);
  nb::class_<BearingMeasurement, Measurement>(
      m, "BearingMeasurement", "The bearing b = atan2(y_ij, x_ij) of robot j seen from robot i.")
      .def(
          "__init__",
          [](BearingMeasurement* self, double bearing, double stddev, bool gate, double gate_chi2) {
            require_finite(bearing, "bearing");
            require_positive(stddev, "stddev");
            new (self) BearingMeasurement(bearing, stddev, make_gate(gate, gate_chi2));
          },
          "bearing"_a, "stddev"_a, "gate"_a = false, "gate_chi2"_a = 10.83,
          "bearing (rad) and its noise std (rad).");

  auto ekf = nb::class_<Ekf>(m, "Ekf", "The relative EKF of the paper (eq. 3-4), `ekf:` of the config.");
  ekf.def(
         "__init__",
         [](Ekf* self, const ConfigArg& config) { new (self) Ekf(to_config(config).config.ekf); },
         "config"_a = nb::none(),
         "Starts at ekf.initial_state with P = diag(ekf.P0_diag) of the configuration.")
      .def(
          "reset",
          [](Ekf& f, const ArrayLike<State>& x, const ArrayLike<Covariance>& P) {
            require_finite(x.value, "x");
            require_finite(P.value, "P");
            f.reset(x, P);
          },
          "x"_a, "P"_a, "Restarts the filter at x with covariance P.");
  bind_filter_steps<Ekf>(ekf);

  auto bank = nb::class_<EkfBankFilter>(
      m, "EkfBank",
      "The bank of relative EKFs (a Gaussian sum) against the mirror ambiguity: started on the\n"
      "first range circle, one EKF per (bearing, yaw) hypothesis, reporting the most likely\n"
      "(`estimator:` and `ekf:` of the config; estimator.kind is not read: always a bank).");
  bank.def(
          "__init__",
          [](EkfBankFilter* self, const ConfigArg& config) {
            const Config c = to_config(config).config;
            new (self) EkfBankFilter(c.estimator, c.ekf);
          },
          "config"_a = nb::none())
      .def_prop_ro("hypotheses", &EkfBankFilter::hypotheses, "Live hypotheses.")
      .def_prop_ro("restarts", &EkfBankFilter::restarts,
                   "Times the bank restarted on inconsistent innovations.")
      .def_prop_ro("log_weights", &EkfBankFilter::log_weights,
                   "Log-weights of the live hypotheses (max = 0).");
  bind_filter_steps<EkfBankFilter>(bank);

  bind_control(m);
}
