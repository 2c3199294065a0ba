#pragma once
// The pieces of the extension anglegw._core, one file each: the DBC codec (dbc_bindings.cpp),
// logs (log_bindings.cpp), calibration (calib_bindings.cpp) and the replay (replay_bindings.cpp).
// Every C++ Error becomes a Python exception of its kind carrying the CLI's message
// (`file:line:col: ...`); the GIL is released while C++ reads, decodes, fits or replays.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "anglegw/common/error.hpp"

namespace anglegw::python {

namespace py = pybind11;

void bind_errors(py::module_& m);
void bind_dbc(py::module_& m);
void bind_logs(py::module_& m);
void bind_calibration(py::module_& m);
void bind_replay(py::module_& m);

// Raises the Python exception of the error's kind: BadDataError (a ValueError), UsageError, or
// IoError (an OSError); all are anglegw.Error.
[[noreturn]] void raise(const Error& error);

// A str or os.PathLike as a path string.
[[nodiscard]] std::string path_string(const py::object& path);

// A numpy array that owns `values` (moved, not copied), shaped `shape`.
template <typename T>
py::array_t<T> to_numpy(std::vector<T>&& values, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(std::move(shape), owned->data(), free_when_done);
}
template <typename T>
py::array_t<T> to_numpy(std::vector<T>&& values) {
  const auto n = static_cast<py::ssize_t>(values.size());
  return to_numpy(std::move(values), std::vector<py::ssize_t>{n});
}

}  // namespace anglegw::python
