#pragma once
// A tester's CALIB_CMD through the role binding: COMMAND, SEQUENCE and, for every command but NOP,
// FRESHNESS (the low 8 bits) and the MAC over the full freshness (command_mac.hpp). Used by
// `anglegw command`, the test harnesses and the docs' worked example; the E2E seal (CRC, COUNTER)
// is the caller's, last.

#include <cstdint>

#include "anglegw/protocol/command_mac.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::protocol {

inline constexpr std::uint8_t kNopCommand = 0;

// Prepares `frame` as the binding's CALIB_CMD and writes the command; `authenticator` may be null
// for NOP (or for a stranger's frame: MAC and freshness stay 0). False when CALIB_CMD is unbound
// or libcrypto failed.
[[nodiscard]] inline bool write_command(const ResolvedRoles& roles, const CommandAuthenticator* authenticator,
                                        std::uint8_t command, std::uint8_t sequence, std::uint32_t freshness,
                                        Frame& frame) noexcept {
  const BoundMessage* message = roles.message(MessageSlot::kCalibCmd);
  if (message == nullptr || !roles.prepare(MessageSlot::kCalibCmd, frame)) return false;
  const auto payload = frame.payload();
  roles.write(Role::kCommand, static_cast<double>(command), payload);
  roles.write(Role::kCommandSequence, static_cast<double>(sequence), payload);
  if (command == kNopCommand || authenticator == nullptr) return true;
  const auto mac = authenticator->mac(message->e2e.data_id, command, sequence, freshness);
  if (!mac) return false;
  roles.write(Role::kCommandFreshness, static_cast<double>(freshness & 0xFF), payload);
  roles.write(Role::kCommandMac, static_cast<double>(*mac), payload);
  return true;
}

}  // namespace anglegw::protocol
