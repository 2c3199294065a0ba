#pragma once
// The shipped dbc/anglegw.dbc, compiled into the library: every command's default DBC, so an
// installed binary needs no file beside it and refers to no source tree.

#include <string_view>

namespace anglegw::dbc {

[[nodiscard]] std::string_view embedded_anglegw_dbc();
inline constexpr std::string_view kEmbeddedDbcName = "<embedded anglegw.dbc>";

}  // namespace anglegw::dbc
