#pragma once
// The shipped dbc/anglegw.dbc, compiled into the binary (the gateway's embedded default).

#include <string_view>

namespace anglegw::gateway {

std::string_view embedded_anglegw_dbc();
inline constexpr std::string_view kEmbeddedDbcName = "<embedded anglegw.dbc>";

}  // namespace anglegw::gateway
