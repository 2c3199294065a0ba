// Errors: one Python exception class per ErrorKind, all under anglegw.Error, so that a script
// catches what the CLI would have exited with (1 bad data, 2 usage, 3 I/O) and prints the same
// message.

#include <filesystem>

#include "bindings.hpp"

namespace anglegw::python {
namespace {

// Created once by bind_errors (module import), read by raise().
PyObject* g_bad_data = nullptr;
PyObject* g_usage = nullptr;
PyObject* g_io = nullptr;

PyObject* new_exception(py::module_& m, const char* name, PyObject* bases, const char* doc) {
  const std::string qualified = std::string("anglegw.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases, nullptr);
  if (type == nullptr) throw py::error_already_set();
  m.add_object(name, py::handle(type));
  return type;
}

}  // namespace

void bind_errors(py::module_& m) {
  PyObject* base = new_exception(m, "Error", PyExc_Exception,
                                 "Every error of anglegw; the message is the CLI's (`file:line:col: ...`).");
  py::tuple bad_data_bases = py::make_tuple(py::handle(base), py::handle(PyExc_ValueError));
  g_bad_data = new_exception(m, "BadDataError", bad_data_bases.ptr(),
                             "A malformed file, frame or value (the CLI's exit code 1).");
  py::tuple usage_bases = py::make_tuple(py::handle(base), py::handle(PyExc_ValueError));
  g_usage = new_exception(m, "UsageError", usage_bases.ptr(),
                          "A request that cannot apply: an unknown message, a bad option (exit code 2).");
  py::tuple io_bases = py::make_tuple(py::handle(base), py::handle(PyExc_OSError));
  g_io = new_exception(m, "IoError", io_bases.ptr(),
                       "The system said no: a file missing or unreadable, a write failed (exit code 3).");
}

void raise(const Error& error) {
  PyObject* type = error.kind == ErrorKind::kIo ? g_io : error.kind == ErrorKind::kUsage ? g_usage : g_bad_data;
  PyErr_SetString(type, error.message.c_str());
  throw py::error_already_set();
}

std::string path_string(const py::object& path) {
  if (py::isinstance<py::str>(path)) return path.cast<std::string>();
  py::object fspath = py::module_::import("os").attr("fspath");
  py::object converted = fspath(path);
  if (py::isinstance<py::bytes>(converted)) return converted.cast<std::string>();
  return converted.cast<std::string>();
}

}  // namespace anglegw::python
