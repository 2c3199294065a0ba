// E2E protection: checksum algorithms (against recorded vehicle frames and independent
// implementations written here), the counter state machine, sealing, INPUT_ERROR hold.

#include "anglegw/protocol/e2e.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

namespace {

using namespace anglegw::protocol;  // NOLINT(google-build-using-namespace)

using Payload = std::array<std::uint8_t, 8>;

// --- independent reference implementations -------------------------------------------------

std::uint8_t ref_crc8(std::uint8_t poly, const std::vector<std::uint8_t>& data) {
  std::uint8_t reg = 0xFF;
  for (std::uint8_t byte : data) {
    for (int bit = 7; bit >= 0; --bit) {
      const bool feedback = (((reg >> 7) ^ (byte >> bit)) & 1) != 0;
      reg = static_cast<std::uint8_t>(reg << 1);
      if (feedback) {
        reg = static_cast<std::uint8_t>(reg ^ poly);
      }
    }
  }
  return static_cast<std::uint8_t>(reg ^ 0xFF);
}

// The anglegw default: bytes 1..n-1 then the data id (CRC in byte 0).
std::uint8_t ref_anglegw_crc(const Payload& p, std::uint8_t data_id) {
  std::vector<std::uint8_t> data(p.begin() + 1, p.end());
  data.push_back(data_id);
  return ref_crc8(0x2F, data);
}

// Hyundai SAS11 nibble checksum, nibble by nibble.
std::uint8_t ref_sas11(const std::vector<std::uint8_t>& p) {
  unsigned x = 0;
  for (std::size_t nibble = 0; nibble < p.size() * 2; ++nibble) {
    if (nibble == 9) {
      continue;  // byte 4, high nibble: the checksum
    }
    x ^= (p[nibble / 2] >> ((nibble % 2) * 4)) & 0x0Fu;
  }
  return static_cast<std::uint8_t>(x);
}

E2eConfig anglegw_config(std::uint8_t data_id) {
  E2eConfig c;
  c.data_id = data_id;
  return c;
}

Payload frame_with_counter(const E2eConfig& c, std::uint8_t counter, std::uint8_t fill = 0x5A) {
  Payload p{};
  for (std::size_t i = 0; i < p.size(); ++i) {
    p[i] = static_cast<std::uint8_t>(fill + i * 17);
  }
  seal(c, p, counter);
  return p;
}

// --- checksum algorithms ------------------------------------------------------------------

TEST(e2e_checksum, crc8h2f_equals_reference_over_other_bytes_and_data_id) {
  constexpr unsigned kSeed = 4711;
  std::mt19937 rng(kSeed);
  for (int round = 0; round < 500; ++round) {
    Payload p{};
    for (auto& b : p) {
      b = static_cast<std::uint8_t>(rng());
    }
    const auto id = static_cast<std::uint8_t>(rng());
    const E2eConfig c = anglegw_config(id);
    ASSERT_EQ(compute_checksum(c, p), ref_anglegw_crc(p, id)) << "seed " << kSeed << " round " << round;
  }
}

TEST(e2e_checksum, checksum_ignores_its_own_field) {
  const E2eConfig c = anglegw_config(0x30);
  Payload p{0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07};
  const auto a = compute_checksum(c, p);
  p[0] = 0xEE;
  EXPECT_EQ(compute_checksum(c, p), a);
}

TEST(e2e_checksum, data_id_changes_the_crc) {
  const Payload p{0, 0x03, 0x10, 0x20, 0x30, 0x40, 0x50, 0x60};
  EXPECT_NE(compute_checksum(anglegw_config(0x10), p), compute_checksum(anglegw_config(0x11), p));
  E2eConfig without = anglegw_config(0x10);
  without.append_data_id = false;
  std::vector<std::uint8_t> rest(p.begin() + 1, p.end());
  EXPECT_EQ(compute_checksum(without, p), ref_crc8(0x2F, rest));
}

// Recorded LWI_01 (0x86) frames of a VW MQB car, one per counter value, each carrying the
// CRC the steering angle sensor sent (from opendbc's checksum regression data).
constexpr std::array<Payload, 16> kVwLwi01Frames{{
    {0x6b, 0x00, 0xbd, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0xee, 0x01, 0x0a, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0xd8, 0x02, 0xa9, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0x03, 0x03, 0xbe, 0xa2, 0x12, 0x00, 0x00, 0x00},
    {0x7b, 0x04, 0x31, 0x20, 0x03, 0x00, 0x00, 0x00},
    {0x8b, 0x05, 0xe2, 0x85, 0x09, 0x00, 0x00, 0x00},
    {0x63, 0x06, 0x13, 0x21, 0x00, 0x00, 0x00, 0x00},
    {0x66, 0x07, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0x49, 0x08, 0x0d, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0x5f, 0x09, 0x7e, 0x60, 0x01, 0x00, 0x00, 0x00},
    {0xaf, 0x0a, 0x72, 0x20, 0x00, 0x00, 0x00, 0x00},
    {0x59, 0x0b, 0x1b, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0xa8, 0x0c, 0x06, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0xbc, 0x0d, 0x72, 0x20, 0x00, 0x00, 0x00, 0x00},
    {0xf9, 0x0e, 0x0f, 0x00, 0x00, 0x00, 0x00, 0x00},
    {0x60, 0x0f, 0x62, 0xc0, 0x00, 0x00, 0x00, 0x00},
}};

E2eConfig vw_profile2(std::uint8_t constant) {
  E2eConfig c;
  c.algorithm = E2eAlgorithm::kAutosarP2;
  c.data_id_list.fill(constant);
  return c;
}

TEST(e2e_checksum, autosar_p2_matches_recorded_vw_lwi01_frames) {
  const E2eConfig c = vw_profile2(0x86);
  ASSERT_TRUE(validate(c));
  for (const auto& frame : kVwLwi01Frames) {
    EXPECT_EQ(compute_checksum(c, frame), frame[0]) << "counter " << (frame[1] & 0x0F);
    EXPECT_TRUE(checksum_ok(c, frame));
  }
  // And the plain CRC-8H2F without the data id explains none of them.
  E2eConfig plain = anglegw_config(0);
  plain.append_data_id = false;
  int matches = 0;
  for (const auto& frame : kVwLwi01Frames) {
    matches += compute_checksum(plain, frame) == frame[0] ? 1 : 0;
  }
  EXPECT_LE(matches, 1);
}

// Recorded ESP_21 (0xFD) frames: their DataIDList really varies with the counter.
TEST(e2e_checksum, autosar_p2_indexes_the_data_id_list_by_counter) {
  E2eConfig c;
  c.algorithm = E2eAlgorithm::kAutosarP2;
  c.data_id_list = {0xB4, 0xEF, 0xF8, 0x49, 0x1E, 0xE5, 0xC2, 0xC0,
                    0x97, 0x19, 0x3C, 0xC9, 0xF1, 0x98, 0xD6, 0x61};
  const std::array<Payload, 4> frames{{
      {0x66, 0xd0, 0x1f, 0x80, 0x45, 0x05, 0x00, 0x00},
      {0x87, 0xd1, 0x1f, 0x80, 0x52, 0x05, 0x00, 0x00},
      {0xcd, 0xd2, 0x1f, 0x80, 0x50, 0x06, 0x00, 0x00},
      {0xfb, 0xdf, 0x1f, 0x80, 0x46, 0x00, 0x00, 0x00},
  }};
  for (const auto& frame : frames) {
    EXPECT_TRUE(checksum_ok(c, frame)) << "counter " << (frame[1] & 0x0F);
  }
  // A constant list cannot explain them all.
  E2eConfig constant = c;
  constant.data_id_list.fill(0xB4);
  EXPECT_FALSE(checksum_ok(constant, frames[1]));
}

TEST(e2e_checksum, sae_j1850_equals_reference) {
  E2eConfig c = anglegw_config(0x42);
  c.algorithm = E2eAlgorithm::kCrc8SaeJ1850;
  const Payload p{0, 0x07, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66};
  std::vector<std::uint8_t> data(p.begin() + 1, p.end());
  data.push_back(0x42);
  EXPECT_EQ(compute_checksum(c, p), ref_crc8(0x1D, data));
}

TEST(e2e_checksum, sae_j1850_in_last_byte_without_data_id) {
  // Layout of e.g. FCA Giorgio frames: checksum in the last byte, no data id. Recorded EPS frame.
  E2eConfig c;
  c.algorithm = E2eAlgorithm::kCrc8SaeJ1850;
  c.append_data_id = false;
  c.length = 6;
  c.checksum = {5, 0, 8};
  c.counter = {4, 0, 4};
  ASSERT_TRUE(validate(c));
  const std::array<std::uint8_t, 6> frame{0x17, 0x51, 0x97, 0xcc, 0x00, 0xdf};
  EXPECT_TRUE(checksum_ok(c, frame));
}

TEST(e2e_checksum, xor_of_other_bytes_and_data_id) {
  E2eConfig c = anglegw_config(0x0F);
  c.algorithm = E2eAlgorithm::kXor;
  const Payload p{0xAA, 0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40};
  EXPECT_EQ(compute_checksum(c, p), 0x7F ^ 0x0F);
  c.append_data_id = false;
  EXPECT_EQ(compute_checksum(c, p), 0x7F);
}

E2eConfig sas11_config() {
  E2eConfig c;
  c.algorithm = E2eAlgorithm::kHyundaiSas11;
  c.length = 5;
  c.counter = {4, 0, 4};   // MsgCount : 32|4@1+
  c.checksum = {4, 4, 4};  // CheckSum : 36|4@1+
  c.append_data_id = false;
  return c;
}

TEST(e2e_checksum, hyundai_sas11_equals_nibble_reference) {
  const E2eConfig c = sas11_config();
  ASSERT_TRUE(validate(c));
  constexpr unsigned kSeed = 688;
  std::mt19937 rng(kSeed);
  for (int round = 0; round < 500; ++round) {
    std::vector<std::uint8_t> p(5);
    for (auto& b : p) {
      b = static_cast<std::uint8_t>(rng());
    }
    ASSERT_EQ(compute_checksum(c, p), ref_sas11(p)) << "seed " << kSeed << " round " << round;
    seal(c, p, static_cast<std::uint8_t>(round & 0x0F));
    ASSERT_EQ(p[4] >> 4, ref_sas11(p));
    ASSERT_EQ(p[4] & 0x0F, round & 0x0F);
  }
  // Worked example: angle -12.3 deg (raw -123 = 0xFF85), speed 0, stat 0, counter 5.
  std::vector<std::uint8_t> p{0x85, 0xFF, 0x00, 0x00, 0x05};
  seal(c, p, 5);
  // nibbles 5^8^F^F^0^0^0^0^5 = 0x8
  EXPECT_EQ(p[4], 0x85);
}

std::uint8_t custom_sum(const E2eConfig& /*config*/, std::span<const std::uint8_t> payload) noexcept {
  unsigned s = 0;
  for (std::size_t i = 1; i < payload.size(); ++i) {
    s += payload[i];
  }
  return static_cast<std::uint8_t>(s);
}

TEST(e2e_checksum, custom_function_plugs_in) {
  E2eConfig c;
  c.algorithm = E2eAlgorithm::kCustom;
  EXPECT_FALSE(validate(c));
  c.custom = custom_sum;
  ASSERT_TRUE(validate(c));
  Payload p{0, 0, 1, 2, 3, 4, 5, 6};
  seal(c, p, 2);
  EXPECT_EQ(p[0], 2 + 1 + 2 + 3 + 4 + 5 + 6);
  E2eChecker checker(c);
  EXPECT_EQ(checker.check(p).status, E2eStatus::kInitial);
}

TEST(e2e_checksum, none_accepts_any_checksum) {
  E2eConfig c;
  c.algorithm = E2eAlgorithm::kNone;
  Payload p{0x12, 0x01, 0, 0, 0, 0, 0, 0};
  EXPECT_TRUE(checksum_ok(c, p));
  E2eChecker checker(c);
  EXPECT_EQ(checker.check(p).status, E2eStatus::kInitial);
  p[1] = 0x02;
  EXPECT_EQ(checker.check(p).status, E2eStatus::kOk);
  EXPECT_EQ(checker.check(p).status, E2eStatus::kRepeated);  // the counter is still checked
}

// --- configuration --------------------------------------------------------------------------

TEST(e2e_config, names_round_trip) {
  for (std::size_t i = 0; i < kE2eAlgorithmCount; ++i) {
    const auto a = static_cast<E2eAlgorithm>(i);
    EXPECT_EQ(parse_e2e_algorithm(to_string(a)), a);
  }
  EXPECT_EQ(parse_e2e_algorithm("profile2"), E2eAlgorithm::kAutosarP2);
  EXPECT_EQ(parse_e2e_algorithm("j1850"), E2eAlgorithm::kCrc8SaeJ1850);
  EXPECT_FALSE(parse_e2e_algorithm("crc32"));
  EXPECT_EQ(to_string(E2eStatus::kCrcError), "crc_error");
}

TEST(e2e_config, validate_rejects_bad_layouts) {
  EXPECT_TRUE(validate(E2eConfig{}));
  E2eConfig c;
  c.checksum = {0, 4, 4};
  EXPECT_FALSE(validate(c));  // CRC-8 in a nibble
  c = {};
  c.counter = {0, 0, 4};
  EXPECT_FALSE(validate(c));  // overlaps the CRC byte
  c = {};
  c.counter = {8, 0, 4};
  EXPECT_FALSE(validate(c));  // beyond the 8-byte payload
  c = {};
  c.counter = {1, 6, 4};
  EXPECT_FALSE(validate(c));  // crosses a byte boundary
  c = {};
  c.max_delta = 16;
  EXPECT_FALSE(validate(c));
  c = {};
  c.max_delta = 0;
  EXPECT_FALSE(validate(c));
  c = sas11_config();
  c.checksum = {4, 2, 4};
  EXPECT_FALSE(validate(c));  // not nibble aligned
  c = vw_profile2(0x86);
  c.counter = {};
  EXPECT_FALSE(validate(c));  // profile 2 needs its counter
  c = {};
  c.checksum = {0, 1, 7};
  const auto r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("8-bit"), std::string::npos) << r.error();
}

// --- counter state machine ------------------------------------------------------------------

class e2e_checker : public ::testing::Test {
 protected:
  E2eConfig config_ = anglegw_config(0x10);
  E2eChecker checker_{config_};
  E2eResult feed(std::uint8_t counter, std::int64_t t_ns = 0) {
    return checker_.check(frame_with_counter(config_, counter), t_ns);
  }
};

TEST_F(e2e_checker, first_frame_is_initial_then_ok_in_sequence_across_the_wrap) {
  EXPECT_EQ(feed(13).status, E2eStatus::kInitial);
  for (int c : {14, 15, 0, 1, 2}) {
    const auto r = feed(static_cast<std::uint8_t>(c));
    EXPECT_EQ(r.status, E2eStatus::kOk) << c;
    EXPECT_EQ(r.counter, c);
  }
  EXPECT_EQ(checker_.counters().ok, 5u);
  EXPECT_EQ(checker_.counters().initial, 1u);
  EXPECT_EQ(checker_.counters().rejected(), 0u);
}

TEST_F(e2e_checker, repeated_counter_is_rejected_and_does_not_move_the_state) {
  feed(4);
  EXPECT_EQ(feed(4).status, E2eStatus::kRepeated);
  EXPECT_FALSE(feed(4).accepted());
  EXPECT_EQ(feed(5).status, E2eStatus::kOk);
  EXPECT_EQ(checker_.counters().repeated, 2u);
}

TEST_F(e2e_checker, gaps_up_to_max_delta_are_lost_frames) {
  feed(0);
  auto r = feed(2);  // d = 2: one lost
  EXPECT_EQ(r.status, E2eStatus::kLost);
  EXPECT_EQ(r.lost, 1);
  EXPECT_TRUE(r.accepted());
  r = feed(5);  // d = 3: two lost
  EXPECT_EQ(r.status, E2eStatus::kLost);
  EXPECT_EQ(r.lost, 2);
  r = feed(9);  // d = 4 > MaxDelta 3: resync
  EXPECT_EQ(r.status, E2eStatus::kResync);
  EXPECT_EQ(r.lost, 0);
  EXPECT_EQ(feed(10).status, E2eStatus::kOk);  // synchronised to the new counter
  const auto& n = checker_.counters();
  EXPECT_EQ(n.lost_events, 2u);
  EXPECT_EQ(n.lost_frames, 3u);
  EXPECT_EQ(n.resync, 1u);
  EXPECT_EQ(n.accepted(), 5u);
}

TEST_F(e2e_checker, gap_across_the_wrap_counts_modulo_16) {
  feed(14);
  const auto r = feed(1);  // 14 -> 1: d = 3
  EXPECT_EQ(r.status, E2eStatus::kLost);
  EXPECT_EQ(r.lost, 2);
  EXPECT_EQ(feed(0).status, E2eStatus::kResync);  // d = 15: a step backwards resyncs
}

TEST_F(e2e_checker, max_delta_is_configurable) {
  config_.max_delta = 1;
  checker_ = E2eChecker(config_);
  feed(0);
  EXPECT_EQ(feed(2).status, E2eStatus::kResync);
  config_.max_delta = 15;
  checker_ = E2eChecker(config_);
  feed(0);
  const auto r = feed(15);
  EXPECT_EQ(r.status, E2eStatus::kLost);
  EXPECT_EQ(r.lost, 14);
}

TEST_F(e2e_checker, crc_error_is_rejected_and_keeps_history) {
  feed(3);
  Payload p = frame_with_counter(config_, 4);
  p[5] ^= 0x01;
  const auto r = checker_.check(p);
  EXPECT_EQ(r.status, E2eStatus::kCrcError);
  EXPECT_FALSE(r.accepted());
  EXPECT_EQ(feed(4).status, E2eStatus::kOk);  // the corrupted frame did not consume counter 4
  EXPECT_EQ(checker_.counters().crc_error, 1u);
}

TEST_F(e2e_checker, every_single_bit_flip_is_a_crc_error) {
  feed(0);
  const Payload good = frame_with_counter(config_, 1);
  for (std::size_t byte = 0; byte < good.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      Payload bad = good;
      bad[byte] = static_cast<std::uint8_t>(bad[byte] ^ (1u << bit));
      EXPECT_EQ(checker_.check(bad).status, E2eStatus::kCrcError) << byte << ":" << bit;
    }
  }
  EXPECT_EQ(checker_.check(good).status, E2eStatus::kOk);
}

TEST_F(e2e_checker, frame_of_another_data_id_is_a_crc_error) {
  // A sensor-2 frame (DataID 0x11) arriving under sensor 1's id is caught.
  const Payload other = frame_with_counter(anglegw_config(0x11), 0);
  EXPECT_EQ(checker_.check(other).status, E2eStatus::kCrcError);
}

TEST_F(e2e_checker, wrong_length_is_rejected) {
  const Payload p = frame_with_counter(config_, 0);
  EXPECT_EQ(checker_.check(std::span(p).first(7)).status, E2eStatus::kLengthError);
  EXPECT_EQ(checker_.check(std::span<const std::uint8_t>{}).status, E2eStatus::kLengthError);
  std::array<std::uint8_t, 12> longer{};
  EXPECT_EQ(checker_.check(longer).status, E2eStatus::kLengthError);
  EXPECT_EQ(checker_.counters().length_error, 3u);
  EXPECT_EQ(checker_.check(p).status, E2eStatus::kInitial);
}

TEST_F(e2e_checker, first_frame_after_timeout_resyncs) {
  config_.timeout_ns = 50'000'000;
  checker_ = E2eChecker(config_);
  feed(0, 1'000'000'000);
  EXPECT_EQ(feed(1, 1'010'000'000).status, E2eStatus::kOk);
  const auto r = feed(2, 1'070'000'000);  // 60 ms gap: counter in sequence, but stale
  EXPECT_EQ(r.status, E2eStatus::kResync);
  EXPECT_EQ(feed(3, 1'080'000'000).status, E2eStatus::kOk);
  // After a timeout even the same counter value is a new frame.
  EXPECT_EQ(feed(3, 1'200'000'000).status, E2eStatus::kResync);
  EXPECT_EQ(checker_.counters().resync_timeout, 2u);
}

TEST_F(e2e_checker, reset_makes_the_next_frame_initial) {
  feed(7);
  checker_.reset();
  EXPECT_FALSE(checker_.last_counter());
  EXPECT_EQ(feed(7).status, E2eStatus::kInitial);
  EXPECT_EQ(checker_.last_counter(), 7);
}

TEST_F(e2e_checker, input_error_policy_per_status) {
  EXPECT_FALSE(raises_input_error(E2eStatus::kOk));
  EXPECT_FALSE(raises_input_error(E2eStatus::kInitial));
  for (auto s : {E2eStatus::kLost, E2eStatus::kResync, E2eStatus::kRepeated, E2eStatus::kCrcError,
                 E2eStatus::kLengthError}) {
    EXPECT_TRUE(raises_input_error(s)) << to_string(s);
  }
}

TEST(e2e_checker_counterless, checksum_only_message) {
  E2eConfig c;
  c.counter = {};
  E2eChecker checker(c);
  Payload p{0, 1, 2, 3, 4, 5, 6, 7};
  seal(c, p, 0);
  EXPECT_EQ(checker.check(p).status, E2eStatus::kInitial);
  EXPECT_EQ(checker.check(p).status, E2eStatus::kOk);  // no counter: identical frames are fine
  p[3] = 9;
  EXPECT_EQ(checker.check(p).status, E2eStatus::kCrcError);
}

// --- sealing --------------------------------------------------------------------------------

TEST(e2e_seal, sealed_stream_passes_checker_and_wraps) {
  const E2eConfig c = anglegw_config(0x30);
  E2eSealer sealer(c, 14);
  E2eChecker checker(c);
  for (int i = 0; i < 40; ++i) {
    Payload p{0, 0, static_cast<std::uint8_t>(i), 0x11, 0x22, 0x33, 0x44, 0x55};
    p[1] = 0xA0;  // flag bits beside the counter must survive
    const std::uint8_t counter = sealer.seal(p);
    EXPECT_EQ(counter, (14 + i) % 16);
    EXPECT_EQ(p[1] & 0xF0, 0xA0);
    EXPECT_EQ(p[0], ref_anglegw_crc(p, 0x30));
    const auto r = checker.check(p);
    EXPECT_EQ(r.status, i == 0 ? E2eStatus::kInitial : E2eStatus::kOk) << i;
  }
}

TEST(e2e_seal, fault_injection_by_counter_control) {
  const E2eConfig c = anglegw_config(0x10);
  E2eSealer sealer(c);
  E2eChecker checker(c);
  Payload p{};
  sealer.seal(p);
  checker.check(p);
  sealer.set_next_counter(3);  // skip 1 and 2
  sealer.seal(p);
  const auto r = checker.check(p);
  EXPECT_EQ(r.status, E2eStatus::kLost);
  EXPECT_EQ(r.lost, 2);
  EXPECT_EQ(sealer.next_counter(), 4);
}

TEST(e2e_seal, profile2_sealing_reproduces_recorded_vw_frames) {
  const E2eConfig c = vw_profile2(0x86);
  for (const auto& recorded : kVwLwi01Frames) {
    Payload p = recorded;
    p[0] = 0;
    seal(c, p, static_cast<std::uint8_t>(recorded[1] & 0x0F));
    EXPECT_EQ(p, recorded);
  }
}

// --- INPUT_ERROR hold ----------------------------------------------------------------------

TEST(e2e_input_error_hold, holds_for_at_least_the_hold_time) {
  InputErrorHold hold;
  EXPECT_EQ(hold.hold_ns(), 100'000'000);
  EXPECT_FALSE(hold.active(0));
  EXPECT_FALSE(hold.update(E2eStatus::kOk, 1'000));
  EXPECT_TRUE(hold.update(E2eStatus::kCrcError, 2'000'000));
  EXPECT_TRUE(hold.update(E2eStatus::kOk, 50'000'000));
  EXPECT_TRUE(hold.active(101'999'999));
  EXPECT_FALSE(hold.active(102'000'000));
  // A new event restarts the hold.
  hold.update(E2eStatus::kLost, 90'000'000);
  EXPECT_TRUE(hold.active(189'999'999));
  EXPECT_FALSE(hold.active(190'000'000));
}

TEST(e2e_input_error_hold, configurable_and_clearable) {
  InputErrorHold hold(250'000'000);
  hold.trigger(0);
  EXPECT_TRUE(hold.active(249'000'000));
  hold.clear();
  EXPECT_FALSE(hold.active(1));
}

}  // namespace
