#pragma once
// The Python side of a loaded DBC: the model and its compiled codec, shared by every message and
// signal object handed out (they stay valid as long as any of them lives).

#include <memory>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "anglegw/dbc/loaded.hpp"

namespace anglegw::python {

using SharedDbc = std::shared_ptr<const dbc::LoadedDbc>;

// `anglegw.Database`.
struct DatabaseHandle {
  SharedDbc dbc;
};

// Database._decode_file and _decode_arrays (decode_log.cpp).
void bind_decode_log(pybind11::class_<DatabaseHandle>& database);

}  // namespace anglegw::python
