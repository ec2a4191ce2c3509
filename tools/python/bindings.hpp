// Private to the Python module: what its two sources share.
#pragma once

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include "obsloc/io/config.hpp"

namespace obsloc::python {

namespace nb = nanobind;

// An argument given as a NumPy array (no conversion when it is float64 of the right shape) or
// anything numpy.asarray turns into one (a list, a tuple, an int array): an Eigen fixed-size
// vector or matrix.
template <class M>
struct ArrayLike {
  M value;
  operator const M&() const { return value; }  // NOLINT: what the core's functions take
};

// The `config` argument of every binding (its type in the stubs).
struct ConfigArg {
  nb::handle value;
};

// The `config` argument of every binding: None (the default configuration), an
// obsloc.Config, a dict (nested like default.yaml) or YAML text, validated by io's loader.
// A problem raises obsloc.ConfigError (a ValueError) with io's message: key and value.
LoadedConfig to_config(nb::handle config);
inline LoadedConfig to_config(const ConfigArg& config) { return to_config(config.value); }

// The controllers (base class with Python overrides, NMPC, random) and run_trial.
void bind_control(nb::module_& m);

}  // namespace obsloc::python

namespace nanobind::detail {

template <class M>
struct type_caster<obsloc::python::ArrayLike<M>> {
  using Eigen = make_caster<M>;
  NB_TYPE_CASTER(obsloc::python::ArrayLike<M>, const_name("numpy.typing.ArrayLike"))

  bool from_python(handle src, uint32_t flags, cleanup_list* cleanup) noexcept {
    Eigen direct;
    if (direct.from_python(src, flags, cleanup)) {
      value.value = direct.value;
      return true;
    }
    if (!(flags & static_cast<uint32_t>(cast_flags::convert))) return false;
    PyObject* numpy = PyImport_ImportModule("numpy");
    PyObject* array = numpy != nullptr ? PyObject_CallMethod(numpy, "asarray", "Os", src.ptr(), "float64")
                                       : nullptr;
    Py_XDECREF(numpy);
    if (array == nullptr) {
      PyErr_Clear();
      return false;
    }
    Eigen converted;
    const bool ok = converted.from_python(array, flags, cleanup);
    Py_DECREF(array);
    if (ok) value.value = converted.value;
    return ok;
  }

  static handle from_cpp(const obsloc::python::ArrayLike<M>& v, rv_policy policy,
                         cleanup_list* cleanup) noexcept {
    return Eigen::from_cpp(v.value, policy, cleanup);
  }
};

template <>
struct type_caster<obsloc::python::ConfigArg> {
  NB_TYPE_CASTER(obsloc::python::ConfigArg, const_name("Config | dict[str, object] | str"))
  bool from_python(handle src, uint32_t, cleanup_list*) noexcept {
    value.value = src;  // to_config() checks it
    return true;
  }
  static handle from_cpp(const obsloc::python::ConfigArg& v, rv_policy, cleanup_list*) noexcept {
    return v.value.inc_ref();
  }
};

}  // namespace nanobind::detail
