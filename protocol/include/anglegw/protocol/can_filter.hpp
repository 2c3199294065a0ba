#pragma once
// Receive filters for the SocketCAN transport. Standard (11-bit) and extended (29-bit) identifiers
// are kept apart: a filter for standard 0x100 never passes extended 0x00000100 and vice versa.

#include <cstdint>

#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

struct CanFilter {
  std::uint32_t id = 0;     // identifier bits to match (11 or 29 bits, no flag bits)
  std::uint32_t mask = 0;   // which identifier bits must equal `id` (0 = any id of this kind)
  bool extended = false;    // matches only extended frames if true, only standard frames if false
  bool inverted = false;    // pass frames that do NOT match (CAN_INV_FILTER)

  // Exactly one standard / extended identifier.
  [[nodiscard]] static constexpr CanFilter standard(std::uint32_t id_value) {
    return {id_value & kMaxStandardId, kMaxStandardId, false, false};
  }
  [[nodiscard]] static constexpr CanFilter extended_id(std::uint32_t id_value) {
    return {id_value & kMaxExtendedId, kMaxExtendedId, true, false};
  }
  // A masked range of standard / extended identifiers.
  [[nodiscard]] static constexpr CanFilter standard_masked(std::uint32_t id_value, std::uint32_t mask_value) {
    return {id_value & kMaxStandardId, mask_value & kMaxStandardId, false, false};
  }
  [[nodiscard]] static constexpr CanFilter extended_masked(std::uint32_t id_value, std::uint32_t mask_value) {
    return {id_value & kMaxExtendedId, mask_value & kMaxExtendedId, true, false};
  }
  friend bool operator==(const CanFilter&, const CanFilter&) = default;
};

// The struct can_filter the kernel receives (can_id/can_mask with CAN_EFF_FLAG / CAN_INV_FILTER bits).
struct KernelCanFilter {
  std::uint32_t can_id = 0;
  std::uint32_t can_mask = 0;
  friend bool operator==(const KernelCanFilter&, const KernelCanFilter&) = default;
};

// Kernel encoding: the EFF flag is always in the mask, so the frame kind must match too. RTR frames
// pass the same filters as data frames. Error frames are never matched by id filters (they are
// subscribed separately with CAN_RAW_ERR_FILTER).
[[nodiscard]] KernelCanFilter to_kernel_filter(const CanFilter& filter);

// The kernel's matching rule applied in user space (for tests and offline replay).
[[nodiscard]] bool filter_matches(const CanFilter& filter, const Frame& frame);

}  // namespace anglegw::protocol
