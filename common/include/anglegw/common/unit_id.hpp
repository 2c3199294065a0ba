#pragma once
// A sensor unit's identity as the store records it and `[[sensor]] unit_id` names it: 1 to 32 of
// [A-Za-z0-9._-] (a serial number, a bench label), so it is safe in file names, logs and JSON.

#include <string_view>

namespace anglegw {

inline constexpr std::size_t kMaxUnitIdLength = 32;

[[nodiscard]] constexpr bool is_valid_unit_id(std::string_view id) noexcept {
  if (id.empty() || id.size() > kMaxUnitIdLength) return false;
  for (const char c : id) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

}  // namespace anglegw
