#pragma once
// The frames one Gateway::process() or tick() produced; the owner sends or logs them in order and
// clears the buffer before the next call. The capacity holds the most one call can make (every
// sensor's ANGLE_OUT, GW_STATUS and all CALIB_PARAMS pages in one tick), so nothing is refused;
// should push() ever refuse, the pipeline counts the frame dropped (DROPPED_FRAMES, --stats): a
// frame is never lost unseen.

#include <array>
#include <cstddef>

#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/pipeline_values.hpp"
#include "anglegw/protocol/frame.hpp"

namespace anglegw::gateway {

struct OutputBuffer {
  // One sensor's most in one call: a tick with ANGLE_OUT, GW_STATUS and every CALIB_PARAMS page
  // (a command makes CALIB_ACK and the pages; a sensor frame one ANGLE_OUT).
  static constexpr std::size_t kMaxFramesPerSensor = 1 + 1 + kParamsPages;
  static constexpr std::size_t kCapacity = 32;
  static_assert(kCapacity >= config::kMaxSensors * kMaxFramesPerSensor, "a tick of every sensor must fit");

  std::array<protocol::Frame, kCapacity> frames{};
  std::size_t count = 0;

  // false when full: the caller counts the frame as dropped.
  [[nodiscard]] bool push(const protocol::Frame& frame) noexcept {
    if (count == kCapacity) return false;
    frames[count++] = frame;
    return true;
  }
  // The next free slot, to build a frame in place (nullptr when full); commit() keeps it.
  [[nodiscard]] protocol::Frame* next_slot() noexcept { return count < kCapacity ? &frames[count] : nullptr; }
  void commit() noexcept { ++count; }
  void clear() noexcept { count = 0; }
};

}  // namespace anglegw::gateway
