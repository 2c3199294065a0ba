// anglegw._core: the C++ core of the Python package (see python/anglegw/__init__.py for the API
// users import; this module is its engine).

#include "bindings.hpp"

#include "anglegw/common/version.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "The C++ core of anglegw: DBC codec, CAN logs, calibration and the gateway's replay.";
  m.attr("__version__") = ANGLEGW_VERSION;
  anglegw::python::bind_errors(m);
  anglegw::python::bind_dbc(m);
  anglegw::python::bind_logs(m);
  anglegw::python::bind_calibration(m);
  anglegw::python::bind_replay(m);
}
