// The dtppo Python module's native half (`dtppo._core`); the package `dtppo` (python/dtppo/) wraps it.
// Errors: config errors raise dtppo.ConfigError, bad input (the CLI's usage errors and the libraries'
// std::invalid_argument) ValueError, failed work RuntimeError; every message is the CLI's one line.
#include <cmath>
#include <string>

#include "bindings.h"
#include "command.h"
#include "config/config.h"
#include "one_line.h"

namespace dtppo::python {

py::array_t<double, py::array::c_style> finite_rows(const py::handle& obj, py::ssize_t last, const char* what,
                                                    py::ssize_t* rows) {
  if (!py::isinstance<py::array>(obj) && !py::isinstance<py::sequence>(obj))
    throw py::type_error(std::string(what) + " must be a numpy float array, got " +
                         std::string(py::str(obj.get_type().attr("__name__"))));
  py::array in = py::array::ensure(obj);
  if (!in) throw py::type_error(std::string(what) + " must be a numpy float array");
  const char kind = in.dtype().kind();
  if (kind != 'f')
    throw py::type_error(std::string(what) + " must be a float array (float32 or float64), got dtype " +
                         std::string(py::str(in.dtype())));
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(in);
  if (!a) throw py::type_error(std::string(what) + " must be a float array");
  if (a.ndim() < 1 || a.shape(a.ndim() - 1) != last)
    throw py::value_error(std::string(what) + " must have a last dimension of " + std::to_string(last) +
                          ", got shape " + std::string(py::str(py::tuple(in.attr("shape")))));
  const py::ssize_t n = a.size();
  const double* p = a.data();
  for (py::ssize_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i]))
      throw py::value_error(std::string(what) + " must be finite: element " + std::to_string(i) + " (row " +
                            std::to_string(i / last) + ") is " + std::to_string(p[i]));
  *rows = n / last;
  return a;
}

}  // namespace dtppo::python

namespace {

// As the CLI prints them: one line.
using dtppo::cli::one_line;

}  // namespace

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  m.doc() = "dtppo native module (use the dtppo package: docs/PYTHON.md)";
  static py::exception<dtppo::config::ConfigError> config_error(m, "ConfigError", PyExc_ValueError);
  // Most specific first; pybind11's own exceptions (py::value_error, ...) go on to its translator.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::error_already_set&) {
      throw;
    } catch (const py::builtin_exception&) {
      throw;
    } catch (const dtppo::config::ConfigError& e) {
      config_error(one_line(e.what()).c_str());
    } catch (const dtppo::cli::UsageError& e) {
      PyErr_SetString(PyExc_ValueError, one_line(e.what()).c_str());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, one_line(e.what()).c_str());
    } catch (const std::out_of_range& e) {
      PyErr_SetString(PyExc_IndexError, one_line(e.what()).c_str());
    } catch (const std::runtime_error& e) {
      PyErr_SetString(PyExc_RuntimeError, one_line(e.what()).c_str());
    }
  });
  dtppo::python::bind_env(m);
  dtppo::python::bind_policy(m);
  dtppo::python::bind_checkpoint(m);
}
