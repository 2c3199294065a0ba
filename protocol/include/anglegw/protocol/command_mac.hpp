#pragma once
// SecOC-style authentication of CALIB_CMD (docs/protocol-design.md, "Authenticated commands"):
// the first 24 bits (3 bytes) of AES-128-CMAC (OpenSSL 3 libcrypto, EVP_MAC "CMAC") over
//   DataID (2 bytes, big-endian) | COMMAND | SEQUENCE | freshness (3 bytes, big-endian).
// The frame carries the low 8 bits of the 24-bit freshness; the receiver reconstructs the full
// value as the one in (last, last + 256] with those low bits (reconstruct_freshness).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"

namespace anglegw::protocol {

using CommandKey = std::array<std::uint8_t, 16>;

inline constexpr std::uint32_t kFreshnessMax = 0xFFFFFF;  // 24 bits, carried whole in CALIB_ACK
inline constexpr std::size_t kCommandMacInputBytes = 7;

// The bytes the MAC covers.
[[nodiscard]] constexpr std::array<std::uint8_t, kCommandMacInputBytes> command_mac_input(
    std::uint16_t data_id, std::uint8_t command, std::uint8_t sequence, std::uint32_t freshness) noexcept {
  return {static_cast<std::uint8_t>(data_id >> 8), static_cast<std::uint8_t>(data_id & 0xFF), command, sequence,
          static_cast<std::uint8_t>((freshness >> 16) & 0xFF), static_cast<std::uint8_t>((freshness >> 8) & 0xFF),
          static_cast<std::uint8_t>(freshness & 0xFF)};
}

// The full freshness a frame's low 8 bits stand for, given the last one accepted: the smallest
// value above `last` with those low bits; nullopt past the 24-bit range (the key is worn out).
[[nodiscard]] constexpr std::optional<std::uint32_t> reconstruct_freshness(std::uint32_t last,
                                                                           std::uint8_t low_bits) noexcept {
  std::uint32_t candidate = (last & ~0xFFu) | low_bits;
  if (candidate <= last) candidate += 0x100;
  if (candidate > kFreshnessMax) return std::nullopt;
  return candidate;
}

// "0123…" (32 hex digits) -> key; nullopt when it is not exactly that.
[[nodiscard]] std::optional<CommandKey> parse_command_key(std::string_view hex) noexcept;

class CommandAuthenticator {
 public:
  // Sets the key into a CMAC context once; every mac() reuses it (no allocation per frame).
  [[nodiscard]] static Result<CommandAuthenticator, Error> create(const CommandKey& key);
  CommandAuthenticator(CommandAuthenticator&&) noexcept;
  CommandAuthenticator& operator=(CommandAuthenticator&&) noexcept;
  ~CommandAuthenticator();

  // The truncated MAC: the first three CMAC bytes as the little-endian value of CALIB_CMD's MAC
  // signal (cmac[0] + 256 cmac[1] + 65536 cmac[2], so bytes 5..7 are cmac[0..2]); nullopt only
  // when libcrypto fails.
  [[nodiscard]] std::optional<std::uint32_t> mac(std::uint16_t data_id, std::uint8_t command, std::uint8_t sequence,
                                                 std::uint32_t freshness) const noexcept;
  // The full 16-byte CMAC over any bytes (for the worked example and its test).
  [[nodiscard]] std::optional<std::array<std::uint8_t, 16>> cmac(const std::uint8_t* data,
                                                                 std::size_t length) const noexcept;

 private:
  struct Context;
  explicit CommandAuthenticator(std::unique_ptr<Context> context) noexcept;
  std::unique_ptr<Context> context_;
};

}  // namespace anglegw::protocol
