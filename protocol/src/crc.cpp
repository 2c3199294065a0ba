#include "anglegw/protocol/crc.hpp"

namespace anglegw::protocol {

// Compile-time proof of the tables against the catalogued check values.
namespace {
constexpr std::array<std::uint8_t, 9> kCheckInput{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
constexpr std::uint8_t check_value(const Crc8Spec& spec) {
  Crc8 crc(spec);
  crc.update(kCheckInput);
  return crc.value();
}
static_assert(check_value(kCrc8H2f) == 0xDF, "CRC-8H2F check value");
static_assert(check_value(kCrc8SaeJ1850) == 0x4B, "CRC-8 SAE-J1850 check value");
}  // namespace

std::uint8_t crc8(const Crc8Spec& spec, std::span<const std::uint8_t> bytes) noexcept {
  Crc8 crc(spec);
  crc.update(bytes);
  return crc.value();
}

std::uint8_t crc8_skip_then_id(const Crc8Spec& spec, std::span<const std::uint8_t> payload, std::size_t skip,
                               bool append, std::uint8_t data_id) noexcept {
  const std::size_t count = payload.size() - (skip < payload.size() ? 1 : 0) + (append ? 1 : 0);
  if (spec.powers != nullptr && count > 0 && count <= kCrc8SliceBytes) {
    const Crc8PowerTables& powers = *spec.powers;
    unsigned reg = powers[count - 1][spec.init];
    std::size_t remaining = count;
    for (std::size_t i = 0; i < payload.size(); ++i) {
      if (i != skip) reg ^= powers[--remaining][payload[i]];
    }
    if (append) reg ^= powers[0][data_id];
    return static_cast<std::uint8_t>(reg ^ spec.xorout);
  }
  Crc8 crc(spec);
  for (std::size_t i = 0; i < payload.size(); ++i) {
    if (i != skip) crc.update(payload[i]);
  }
  if (append) crc.update(data_id);
  return crc.value();
}

std::uint8_t crc8_h2f(std::span<const std::uint8_t> bytes) noexcept {
  return crc8(kCrc8H2f, bytes);
}

std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) noexcept {
  return crc8(kCrc8SaeJ1850, bytes);
}

}  // namespace anglegw::protocol
