#pragma once
// Vector ASC details the reader and the writer share.
//
//   date Tue Nov 14 22:13:20.123 2023
//   base hex  timestamps absolute
//   no internal events logged
//   Begin Triggerblock Tue Nov 14 22:13:20.123 2023
//      0.000456 1  123             Rx   d 2 11 22
//      0.001000 1  1FFFFFFFx       Tx   r 8
//      0.002000 CANFD   1 Rx        123                                   1 0 d 32 00 ... 00        0    0     3000        0        0        0        0        0
//      0.003000 1  ErrorFrame // SocketCAN 20000004#0004000000000000
//   End TriggerBlock
//
// CANFD's Flags column: 0x1000 FDF (else a classic frame on an FD channel), 0x2000 BRS, 0x4000
// ESI, 0x10 remote (classic). ErrorFrame lines carry no error class in Vector's format: anglegw
// appends the SocketCAN frame after "// SocketCAN " (asc2log and python-can ignore what follows
// "ErrorFrame"), and reads a plain ErrorFrame as asc2log does: CAN_ERR_BUSERROR, 8 zero bytes.

#include <cstdint>
#include <string_view>

#include "can_dlc.hpp"

namespace anglegw::protocol::detail {

inline constexpr std::uint32_t kAscFlagRemote = 0x00000010;
inline constexpr std::uint32_t kAscFlagFdf = 0x00001000;
inline constexpr std::uint32_t kAscFlagBrs = 0x00002000;
inline constexpr std::uint32_t kAscFlagEsi = 0x00004000;

inline constexpr std::string_view kAscSocketCanTag = "// SocketCAN ";
inline constexpr std::uint32_t kCanErrBusError = 0x00000080;  // CAN_ERR_BUSERROR (linux/can/error.h)

}  // namespace anglegw::protocol::detail
