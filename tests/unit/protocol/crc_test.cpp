// CRC-8 algorithms: catalogue check values, AUTOSAR examples, and the tables against a bitwise
// reference written here.

#include "anglegw/protocol/crc.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <string_view>
#include <vector>

namespace {

using anglegw::protocol::Crc8;
using anglegw::protocol::crc8_h2f;
using anglegw::protocol::crc8_sae_j1850;
using anglegw::protocol::crc8_skip_then_id;
using anglegw::protocol::kCrc8H2f;
using anglegw::protocol::kCrc8SaeJ1850;

// Independent bit-at-a-time CRC-8 (MSB first), the textbook shift register.
std::uint8_t bitwise_crc8(std::uint8_t poly, std::uint8_t init, std::uint8_t xorout,
                          const std::vector<std::uint8_t>& data) {
  std::uint8_t reg = init;
  for (std::uint8_t byte : data) {
    for (int bit = 7; bit >= 0; --bit) {
      const bool in = ((byte >> bit) & 1) != 0;
      const bool top = (reg & 0x80) != 0;
      reg = static_cast<std::uint8_t>(reg << 1);
      if (in != top) {
        reg = static_cast<std::uint8_t>(reg ^ poly);
      }
    }
  }
  return static_cast<std::uint8_t>(reg ^ xorout);
}

std::vector<std::uint8_t> bytes(std::string_view text) {
  return {text.begin(), text.end()};
}

TEST(crc, h2f_check_value) {
  EXPECT_EQ(crc8_h2f(bytes("123456789")), 0xDF);
}

TEST(crc, sae_j1850_check_value) {
  EXPECT_EQ(crc8_sae_j1850(bytes("123456789")), 0x4B);
}

TEST(crc, empty_input_is_init_xor_out) {
  EXPECT_EQ(crc8_h2f({}), 0x00);
  EXPECT_EQ(crc8_sae_j1850({}), 0x00);
}

// Examples of the AUTOSAR CRC library specification (SWS_CRCLibrary, 8-bit CRCs).
struct Example {
  std::vector<std::uint8_t> data;
  std::uint8_t h2f;
  std::uint8_t j1850;
};

TEST(crc, autosar_specification_examples) {
  const std::vector<Example> examples{
      {{0x00, 0x00, 0x00, 0x00}, 0x12, 0x59},
      {{0xF2, 0x01, 0x83}, 0xC2, 0x37},
      {{0x0F, 0xAA, 0x00, 0x55}, 0xC6, 0x79},
      {{0x00, 0xFF, 0x55, 0x11}, 0x77, 0xB8},
      {{0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}, 0x11, 0xCB},
      {{0x92, 0x6B, 0x55}, 0x33, 0x8C},
      {{0xFF, 0xFF, 0xFF, 0xFF}, 0x6C, 0x74},
  };
  for (const auto& e : examples) {
    EXPECT_EQ(crc8_h2f(e.data), e.h2f);
    EXPECT_EQ(crc8_sae_j1850(e.data), e.j1850);
  }
}

TEST(crc, tables_match_bitwise_reference_on_random_data) {
  constexpr unsigned kSeed = 20261213;
  std::mt19937 rng(kSeed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> length(0, 64);
  for (int round = 0; round < 2000; ++round) {
    std::vector<std::uint8_t> data(static_cast<std::size_t>(length(rng)));
    for (auto& b : data) {
      b = static_cast<std::uint8_t>(byte(rng));
    }
    ASSERT_EQ(crc8_h2f(data), bitwise_crc8(0x2F, 0xFF, 0xFF, data)) << "seed " << kSeed << " round " << round;
    ASSERT_EQ(crc8_sae_j1850(data), bitwise_crc8(0x1D, 0xFF, 0xFF, data))
        << "seed " << kSeed << " round " << round;
  }
}

// The sliced E2E form (payload without its CRC byte, then a data id) against the bitwise register
// over the same bytes, for every length up to and past the slicing tables, every skip position
// (and none), with and without the id.
TEST(crc, sliced_skip_then_id_matches_bitwise_reference) {
  constexpr unsigned kSeed = 20261214;
  std::mt19937 rng(kSeed);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int round = 0; round < 200; ++round) {
    for (std::size_t size = 0; size <= 12; ++size) {
      std::vector<std::uint8_t> payload(size);
      for (auto& b : payload) b = static_cast<std::uint8_t>(byte(rng));
      const auto data_id = static_cast<std::uint8_t>(byte(rng));
      for (std::size_t skip = 0; skip <= size; ++skip) {
        for (const bool append : {false, true}) {
          std::vector<std::uint8_t> fed;
          for (std::size_t i = 0; i < size; ++i)
            if (i != skip) fed.push_back(payload[i]);
          if (append) fed.push_back(data_id);
          ASSERT_EQ(crc8_skip_then_id(kCrc8H2f, payload, skip, append, data_id), bitwise_crc8(0x2F, 0xFF, 0xFF, fed))
              << "seed " << kSeed << " size " << size << " skip " << skip << " append " << append;
          ASSERT_EQ(crc8_skip_then_id(kCrc8SaeJ1850, payload, skip, append, data_id),
                    bitwise_crc8(0x1D, 0xFF, 0xFF, fed))
              << "seed " << kSeed << " size " << size << " skip " << skip << " append " << append;
        }
      }
    }
  }
}

TEST(crc, incremental_equals_one_shot) {
  const auto data = bytes("anglegw incremental");
  Crc8 crc(kCrc8H2f);
  for (std::uint8_t b : data) {
    crc.update(b);
  }
  EXPECT_EQ(crc.value(), crc8_h2f(data));

  Crc8 split(kCrc8SaeJ1850);
  split.update(std::span(data).first(5));
  split.update(std::span(data).subspan(5));
  EXPECT_EQ(split.value(), crc8_sae_j1850(data));
}

TEST(crc, constexpr_evaluation) {
  constexpr auto value = [] {
    Crc8 crc(kCrc8H2f);
    constexpr std::array<std::uint8_t, 4> data{0x00, 0xFF, 0x55, 0x11};
    crc.update(data);
    return crc.value();
  }();
  static_assert(value == 0x77);
  EXPECT_EQ(value, 0x77);
}

TEST(crc, single_bit_errors_always_detected) {
  // Any CRC with more than one term in its polynomial detects every single-bit error.
  std::vector<std::uint8_t> data{0x10, 0x20, 0x30, 0x40, 0x50, 0x60, 0x70};
  const std::uint8_t good = crc8_h2f(data);
  for (std::size_t i = 0; i < data.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      auto flipped = data;
      flipped[i] = static_cast<std::uint8_t>(flipped[i] ^ (1u << bit));
      EXPECT_NE(crc8_h2f(flipped), good) << "byte " << i << " bit " << bit;
    }
  }
}

}  // namespace
