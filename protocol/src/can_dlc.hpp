#pragma once
// CAN FD DLC <-> data length (ISO 11898-1), for the formats that store the DLC.

#include <cstdint>

namespace anglegw::protocol::detail {

// CAN FD DLC <-> data length.
[[nodiscard]] constexpr std::uint8_t fd_dlc_for_length(std::uint8_t length) {
  if (length <= 8) return length;
  if (length <= 12) return 9;
  if (length <= 16) return 10;
  if (length <= 20) return 11;
  if (length <= 24) return 12;
  if (length <= 32) return 13;
  if (length <= 48) return 14;
  return 15;
}
[[nodiscard]] constexpr std::uint8_t fd_length_for_dlc(std::uint8_t dlc) {
  constexpr std::uint8_t kLengths[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  return kLengths[dlc & 0x0F];
}

}  // namespace anglegw::protocol::detail
