// CAN filter encoding for the kernel (struct can_filter) and the same rule in user space.

#include "anglegw/protocol/can_filter.hpp"

#include <linux/can.h>

namespace anglegw::protocol {

KernelCanFilter to_kernel_filter(const CanFilter& filter) {
  const std::uint32_t id_mask = filter.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
  KernelCanFilter kernel;
  kernel.can_id = filter.id & id_mask;
  // The EFF flag is always compared, so a standard filter never passes extended frames and vice
  // versa; RTR is not compared, so remote requests pass the same filters as data frames.
  kernel.can_mask = (filter.mask & id_mask) | CAN_EFF_FLAG;
  if (filter.extended) kernel.can_id |= CAN_EFF_FLAG;
  if (filter.inverted) kernel.can_id |= CAN_INV_FILTER;
  return kernel;
}

bool filter_matches(const CanFilter& filter, const Frame& frame) {
  if (frame.is_error()) return false;
  const KernelCanFilter kernel = to_kernel_filter(filter);
  std::uint32_t can_id = frame.id & (frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  if (frame.extended) can_id |= CAN_EFF_FLAG;
  if (frame.is_rtr()) can_id |= CAN_RTR_FLAG;
  const std::uint32_t want = kernel.can_id & ~static_cast<std::uint32_t>(CAN_INV_FILTER);
  const bool match = (can_id & kernel.can_mask) == (want & kernel.can_mask);
  return filter.inverted ? !match : match;
}

}  // namespace anglegw::protocol
