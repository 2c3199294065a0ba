#pragma once
// One CAN or CAN FD frame as it travels through anglegw: fixed size, no heap, copyable.

#include <array>
#include <cstdint>
#include <span>

namespace anglegw::protocol {

// Frame flags (bit set in Frame::flags).
enum FrameFlag : std::uint8_t {
  kFlagFd = 1u << 0,     // CAN FD frame
  kFlagBrs = 1u << 1,    // FD bit-rate switch
  kFlagEsi = 1u << 2,    // FD error state indicator
  kFlagRtr = 1u << 3,    // classic remote transmission request
  kFlagError = 1u << 4,  // kernel error frame (id holds the CAN_ERR_* class bits)
};

inline constexpr std::uint32_t kMaxStandardId = 0x7FF;
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;
inline constexpr std::size_t kMaxClassicLength = 8;
inline constexpr std::size_t kMaxFdLength = 64;

struct Frame {
  std::uint32_t id = 0;      // 11- or 29-bit identifier, without flag bits
  bool extended = false;     // 29-bit identifier
  std::uint8_t flags = 0;    // FrameFlag bits
  std::uint8_t length = 0;   // payload bytes (0-8 classic, 0-64 FD); for RTR the requested length
  std::int64_t timestamp_ns = 0;  // kernel receive time or log time, ns since the epoch; 0 if unknown
  std::array<std::uint8_t, kMaxFdLength> data{};

  [[nodiscard]] bool is_fd() const { return (flags & kFlagFd) != 0; }
  [[nodiscard]] bool is_rtr() const { return (flags & kFlagRtr) != 0; }
  [[nodiscard]] bool is_error() const { return (flags & kFlagError) != 0; }
  [[nodiscard]] std::span<const std::uint8_t> payload() const { return {data.data(), length}; }
  [[nodiscard]] std::span<std::uint8_t> payload() { return {data.data(), length}; }
};

// Frames are keyed by (id, extended): 0x100 standard and 0x00000100 extended are different messages.
struct FrameKey {
  std::uint32_t id = 0;
  bool extended = false;
  friend bool operator==(const FrameKey&, const FrameKey&) = default;
};

// Valid CAN FD payload lengths, and the smallest one that holds `length` bytes.
[[nodiscard]] constexpr std::uint8_t fd_length_for(std::size_t length) {
  constexpr std::array<std::uint8_t, 7> kFdSteps{12, 16, 20, 24, 32, 48, 64};
  if (length <= 8) return static_cast<std::uint8_t>(length);
  for (std::uint8_t step : kFdSteps)
    if (length <= step) return step;
  return 64;
}

}  // namespace anglegw::protocol
