// The parts of the dtppo Python module, one file each (python/*.cpp); module.cpp registers them.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

namespace dtppo::python {

namespace py = pybind11;

void bind_env(py::module_& m);         // env_binding.cpp: BatchedEnv (the core of dtppo.ParallelEnv)
void bind_policy(py::module_& m);      // policy_binding.cpp: Policy (the runtime over a blob)
void bind_checkpoint(py::module_& m);  // checkpoint_binding.cpp: checkpoints, model configs, convert

// A read-only numpy view of `count` rows of memory owned by `owner`: the array keeps the owner alive
// (no copy; the values change when the owner writes them).
template <class T>
py::array owned_view(std::shared_ptr<void> owner, const T* data, std::vector<py::ssize_t> shape,
                     py::dtype dtype = py::dtype::of<T>()) {
  auto* keep = new std::shared_ptr<void>(std::move(owner));
  py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<void>*>(p); });
  py::array a(dtype, std::move(shape), {}, data, base);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

// A float array (float32 or float64) as a C-contiguous float64 array with the last dimension `last`:
// no copy when it already is one. Throws TypeError for another dtype and ValueError for another shape or a
// value that is NaN or infinite; `what` names the argument.
py::array_t<double, py::array::c_style> finite_rows(const py::handle& obj, py::ssize_t last, const char* what,
                                                    py::ssize_t* rows);

}  // namespace dtppo::python
