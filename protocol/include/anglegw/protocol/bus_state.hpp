#pragma once
// CAN controller state decoded from kernel error frames (linux/can/error.h), as read by callers.

#include <cstdint>
#include <string_view>

#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

enum class BusState : std::uint8_t {
  kErrorActive,   // normal operation (also after a restart)
  kErrorWarning,  // an error counter reached 96
  kErrorPassive,  // an error counter reached 128
  kBusOff,        // transmit error counter over 255; the controller left the bus
};

[[nodiscard]] std::string_view to_string(BusState state);

// Error class bits in an error frame's id (Frame::id with kFlagError set); values of linux/can/error.h.
enum ErrorClass : std::uint32_t {
  kErrTxTimeout = 0x001,
  kErrLostArbitration = 0x002,
  kErrController = 0x004,  // data[1]: kCtrl* bits
  kErrProtocol = 0x008,    // data[2], data[3]
  kErrTransceiver = 0x010, // data[4]
  kErrNoAck = 0x020,
  kErrBusOff = 0x040,
  kErrBusError = 0x080,
  kErrRestarted = 0x100,   // controller restarted after bus-off
  kErrCounters = 0x200,    // data[6] = tx error counter, data[7] = rx error counter
  kErrAllClasses = 0x1FFFFFFF,
};

// data[1] bits for kErrController.
enum ControllerError : std::uint8_t {
  kCtrlRxOverflow = 0x01,
  kCtrlTxOverflow = 0x02,
  kCtrlRxWarning = 0x04,
  kCtrlTxWarning = 0x08,
  kCtrlRxPassive = 0x10,
  kCtrlTxPassive = 0x20,
  kCtrlActive = 0x40,  // back to error-active
};

struct BusStatus {
  BusState state = BusState::kErrorActive;
  std::uint32_t restarts = 0;        // kErrRestarted frames seen
  std::uint32_t bus_off_count = 0;   // entries into bus-off
  std::uint8_t tx_error_count = 0;   // from kErrCounters frames, else 0
  std::uint8_t rx_error_count = 0;
  std::uint32_t last_error_class = 0;  // id of the last error frame
  std::int64_t last_error_ns = 0;      // its timestamp
  friend bool operator==(const BusStatus&, const BusStatus&) = default;
};

// What one error frame did to the status.
struct BusStateChange {
  BusState before = BusState::kErrorActive;
  BusState after = BusState::kErrorActive;
  bool restarted = false;  // the frame reported a restart (state is error-active after it)
  [[nodiscard]] bool changed() const { return before != after || restarted; }
};

// Applies one error frame (frame.is_error()) to `status`. Non-error frames leave it unchanged.
// Precedence within a frame: restart, bus-off, passive, warning, active.
BusStateChange apply_error_frame(BusStatus& status, const Frame& frame);

}  // namespace anglegw::protocol
