#pragma once
// Table-driven CRC-8 (MSB first, not reflected), as used by AUTOSAR E2E and vehicle checksums.
//
//   crc8_h2f(bytes)        CRC-8H2F (AUTOSAR, poly 0x2F, init 0xFF, final XOR 0xFF), check 0xDF
//   crc8_sae_j1850(bytes)  CRC-8 SAE-J1850 (poly 0x1D, init 0xFF, final XOR 0xFF), check 0x4B
//
// ("check" is the CRC of the nine ASCII bytes "123456789".) For a CRC over data that is not
// contiguous (a payload with the CRC byte skipped, followed by a data id) use Crc8 and feed it
// byte by byte. The 256-entry tables are built at compile time; nothing allocates.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace anglegw::protocol {

using Crc8Table = std::array<std::uint8_t, 256>;

// The lookup table of an MSB-first CRC-8 with generator polynomial `poly` (x^8 implied).
[[nodiscard]] constexpr Crc8Table make_crc8_table(std::uint8_t poly) noexcept {
  Crc8Table table{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned reg = i;
    for (int bit = 0; bit < 8; ++bit) {
      reg = (reg & 0x80u) != 0 ? ((reg << 1) ^ poly) & 0xFFu : (reg << 1) & 0xFFu;
    }
    table[i] = static_cast<std::uint8_t>(reg);
  }
  return table;
}

// Slicing tables: powers[k - 1][v] is the register after feeding byte v and k − 1 zero bytes
// into a zero register, i.e. the table applied k times. The CRC is linear, so the register after
// bytes s_0 … s_(n−1) is powers[n−1][init] ^ powers[n−1][s_0] ^ powers[n−2][s_1] ^ … ^ powers[0][s_(n−1)]:
// n independent lookups instead of a chain of n dependent ones (a classic CAN frame plus a data id).
inline constexpr std::size_t kCrc8SliceBytes = 9;
using Crc8PowerTables = std::array<Crc8Table, kCrc8SliceBytes>;

[[nodiscard]] constexpr Crc8PowerTables make_crc8_power_tables(const Crc8Table& table) noexcept {
  Crc8PowerTables powers{};
  powers[0] = table;
  for (std::size_t k = 1; k < kCrc8SliceBytes; ++k) {
    for (unsigned v = 0; v < 256; ++v) powers[k][v] = table[powers[k - 1][v]];
  }
  return powers;
}

// A CRC-8 definition: polynomial (its table), initial register value and final XOR, and
// optionally its slicing tables.
struct Crc8Spec {
  const Crc8Table* table;
  std::uint8_t poly;
  std::uint8_t init;
  std::uint8_t xorout;
  const Crc8PowerTables* powers = nullptr;
};

inline constexpr Crc8Table kCrc8H2fTable = make_crc8_table(0x2F);
inline constexpr Crc8Table kCrc8SaeJ1850Table = make_crc8_table(0x1D);
inline constexpr Crc8PowerTables kCrc8H2fPowers = make_crc8_power_tables(kCrc8H2fTable);
inline constexpr Crc8PowerTables kCrc8SaeJ1850Powers = make_crc8_power_tables(kCrc8SaeJ1850Table);

inline constexpr Crc8Spec kCrc8H2f{&kCrc8H2fTable, 0x2F, 0xFF, 0xFF, &kCrc8H2fPowers};
inline constexpr Crc8Spec kCrc8SaeJ1850{&kCrc8SaeJ1850Table, 0x1D, 0xFF, 0xFF, &kCrc8SaeJ1850Powers};

// A running CRC-8: construct, feed bytes in order, read value().
class Crc8 {
 public:
  constexpr explicit Crc8(const Crc8Spec& spec) noexcept
      : table_(spec.table), reg_(spec.init), xorout_(spec.xorout) {}

  constexpr void update(std::uint8_t byte) noexcept {
    reg_ = (*table_)[static_cast<std::uint8_t>(reg_ ^ byte)];
  }
  constexpr void update(std::span<const std::uint8_t> bytes) noexcept {
    for (std::uint8_t byte : bytes) {
      update(byte);
    }
  }
  [[nodiscard]] constexpr std::uint8_t value() const noexcept {
    return static_cast<std::uint8_t>(reg_ ^ xorout_);
  }

 private:
  const Crc8Table* table_;
  std::uint8_t reg_;
  std::uint8_t xorout_;
};

// The CRC of `bytes` under `spec`.
[[nodiscard]] std::uint8_t crc8(const Crc8Spec& spec, std::span<const std::uint8_t> bytes) noexcept;
// The CRC of `payload` without its byte `skip` (none when skip >= size), followed by `data_id` when
// `append` (the AUTOSAR E2E layout). Sliced when the spec has power tables and the data is short.
[[nodiscard]] std::uint8_t crc8_skip_then_id(const Crc8Spec& spec, std::span<const std::uint8_t> payload,
                                             std::size_t skip, bool append, std::uint8_t data_id) noexcept;
[[nodiscard]] std::uint8_t crc8_h2f(std::span<const std::uint8_t> bytes) noexcept;
[[nodiscard]] std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) noexcept;

}  // namespace anglegw::protocol
