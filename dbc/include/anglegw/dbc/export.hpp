#pragma once
// Exporters of the DBC model: the JSON dump (`anglegw dbc dump`), the Markdown document
// (`anglegw dbc doc`, which generates docs/protocol.md) and the JSON tokens both use.

#include <string>
#include <string_view>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/database.hpp"

namespace anglegw::dbc {

// DBC text is often cp1252/latin-1: valid UTF-8 is kept, anything else is read as latin-1.
[[nodiscard]] std::string to_utf8(std::string_view text);
// A quoted JSON string of the UTF-8 text.
[[nodiscard]] std::string json_string(std::string_view text);
// A value as a JSON token: integers exact, doubles shortest round-trip (always with a '.', 'e' or
// 'n' so they stay floats), NaN and infinities as the strings "NaN", "Infinity", "-Infinity".
[[nodiscard]] std::string json_number(const Value& value);

// The whole model as pretty-printed JSON (`indent` spaces).
[[nodiscard]] std::string dump_json(const Database& db, int indent = 2);
// Markdown: a heading `title`, the nodes, and a table of signals per message.
[[nodiscard]] std::string markdown_doc(const Database& db, std::string_view title);

}  // namespace anglegw::dbc
