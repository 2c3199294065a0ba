#pragma once
// DBC parser: text (any section order, CRLF/CR, UTF-8 BOM, cp1252/latin-1 bytes kept as-is)
// into a Database. A file either loads with every message it contains or fails with one
// `file:line:col: message` error naming the token found and what was expected.
//
//   auto db = anglegw::dbc::load_file("car.dbc", {.strict = false});
//   if (!db) { std::cerr << db.error().to_string() << '\n'; return 1; }
//   for (const auto& w : db->warnings) std::cerr << w.to_string() << '\n';

#include <cstddef>
#include <filesystem>
#include <string_view>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/dbc/database.hpp"

namespace anglegw::dbc {

struct ParseOptions {
  // Overlapping signals, a signal beyond the message length and duplicate names are
  // warnings by default (opendbc's vw_mqb.dbc overlaps on purpose); errors when strict.
  bool strict = false;
  // A standard id over 0x7FF is an error; lenient: load it as an extended id, with a warning.
  // (An extended id over 29 bits is always an error.)
  bool lenient_ids = false;
  // Refuse inputs larger than this (bytes).
  std::size_t max_file_size = std::size_t{256} << 20;
};

// The project's error for a parse error: kIo when the file could not be read, else kBadData.
[[nodiscard]] Error to_error(const ParseError& error);

[[nodiscard]] Result<Database, ParseError> load_file(const std::filesystem::path& path,
                                                     const ParseOptions& options = {});
// `file_name` is used in diagnostics only.
[[nodiscard]] Result<Database, ParseError> parse_string(std::string_view text, const ParseOptions& options = {},
                                                        std::string_view file_name = "<string>");

}  // namespace anglegw::dbc
