#pragma once
// A DBC file (or the embedded anglegw.dbc) loaded together with its compiled codec, at a stable
// address: role bindings keep pointers into both.

#include <memory>
#include <string>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/database.hpp"

namespace anglegw::dbc {

struct LoadedDbc {
  std::string name;  // the path, or kEmbeddedDbcName
  Database database;
  Codec codec;
};

// Loads `path` ("" = the embedded anglegw.dbc); the parser's warnings are appended to `warnings`.
// Errors: kIo when the file cannot be read, kBadData when it does not parse.
[[nodiscard]] Result<std::unique_ptr<LoadedDbc>, Error> load_dbc(const std::string& path, bool strict,
                                                                       std::vector<std::string>* warnings = nullptr);
// Compiles an already parsed database.
[[nodiscard]] std::unique_ptr<LoadedDbc> adopt_dbc(Database database, std::string name);

}  // namespace anglegw::dbc
