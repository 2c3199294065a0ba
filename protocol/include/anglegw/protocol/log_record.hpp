#pragma once
// One record of a CAN log, whatever its format: the frame, the interface it was seen on and, when
// the log says so, its direction (candump -L's " R"/" T", ASC's Rx/Tx, BLF's Tx flag).

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

inline constexpr std::size_t kMaxInterfaceNameLength = 15;  // IFNAMSIZ - 1

enum class Direction : std::uint8_t { kUnknown, kRx, kTx };

struct LogRecord {
  Frame frame;
  std::array<char, kMaxInterfaceNameLength + 1> interface{};  // NUL-terminated
  Direction direction = Direction::kUnknown;

  [[nodiscard]] std::string_view interface_name() const;
  // Copies at most kMaxInterfaceNameLength characters.
  void set_interface_name(std::string_view name);
};

}  // namespace anglegw::protocol
