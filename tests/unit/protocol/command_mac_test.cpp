// Authenticated commands (SecOC style): AES-128-CMAC from libcrypto checked against RFC 4493's
// vectors, the worked example of docs/protocol-design.md byte for byte, the freshness
// reconstruction, and the MAC and frame of docs/examples/anglegw_command.py (python3-cryptography)
// equal to ours on random commands (fixed seed).

#include "anglegw/protocol/command_mac.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <string>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/command_frame.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "test_files.hpp"
#include "test_paths.hpp"

namespace anglegw::protocol {
namespace {

constexpr const char* kRfcKey = "2b7e151628aed2a6abf7158809cf4f3c";  // RFC 4493's key, the docs' example key

CommandAuthenticator authenticator() {
  auto created = CommandAuthenticator::create(*parse_command_key(kRfcKey));
  EXPECT_TRUE(created) << (created ? "" : created.error().message);
  return std::move(created.value());
}

std::string hex(const std::uint8_t* data, std::size_t length) {
  std::string text;
  char byte[3];
  for (std::size_t i = 0; i < length; ++i) {
    std::snprintf(byte, sizeof byte, "%02X", data[i]);
    text += byte;
  }
  return text;
}

struct Shipped {
  dbc::Database database;
  std::unique_ptr<dbc::Codec> codec;
  std::unique_ptr<ResolvedRoles> roles[2];
  Shipped() {
    auto db = dbc::load_file(test::source_dir() / "dbc" / "anglegw.dbc");
    EXPECT_TRUE(db);
    database = std::move(db).value();
    codec = std::make_unique<dbc::Codec>(database);
    for (int sensor = 1; sensor <= 2; ++sensor) {
      const std::vector<DbcSource> sources{{"anglegw.dbc", &database, codec.get()}};
      auto resolved = ResolvedRoles::resolve(default_role_map(sensor), sources);
      EXPECT_TRUE(resolved);
      roles[sensor - 1] = std::make_unique<ResolvedRoles>(std::move(resolved).value());
    }
  }
};

// A sealed CALIB_CMD as the CLI sends it (its counter starts at 0).
Frame sealed_command(const ResolvedRoles& roles, const CommandAuthenticator& auth, std::uint8_t command,
                     std::uint8_t sequence, std::uint32_t freshness) {
  Frame frame;
  EXPECT_TRUE(write_command(roles, &auth, command, sequence, freshness, frame));
  E2eSealer(roles.message(MessageSlot::kCalibCmd)->e2e).seal(frame.payload());
  return frame;
}

TEST(CommandMac, Rfc4493Vectors) {
  const auto auth = authenticator();
  const auto empty = auth.cmac(nullptr, 0);
  ASSERT_TRUE(empty);
  EXPECT_EQ(hex(empty->data(), 16), "BB1D6929E95937287FA37D129B756746");
  const std::uint8_t block[16] = {0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96,
                                  0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93, 0x17, 0x2a};
  const auto one = auth.cmac(block, sizeof block);
  ASSERT_TRUE(one);
  EXPECT_EQ(hex(one->data(), 16), "070A16B46B4D4144F79BDD9DD04A287C");
}

TEST(CommandMac, TheWorkedExampleOfTheDocs) {
  // docs/protocol-design.md: sensor 1 (DataID 0x60), SET_ZERO, SEQUENCE 7, freshness 1.
  const auto auth = authenticator();
  const auto input = command_mac_input(0x60, 1, 7, 1);
  EXPECT_EQ(hex(input.data(), input.size()), "00600107000001");
  const auto full = auth.cmac(input.data(), input.size());
  ASSERT_TRUE(full);
  EXPECT_EQ(hex(full->data(), 16), "8F3628A25B757D1609CBAB95C1CF2601");
  EXPECT_EQ(auth.mac(0x60, 1, 7, 1), 0x28368Fu) << "the first three bytes, as the Intel MAC signal reads them";
  const Shipped shipped;
  const Frame frame = sealed_command(*shipped.roles[0], auth, 1, 7, 1);
  EXPECT_EQ(frame.id, 0x6C0u);
  EXPECT_EQ(hex(frame.data.data(), frame.length), "0A000107018F3628");
}

TEST(CommandMac, FreshnessIsTheSmallestValueAboveTheLastWithTheLowBits) {
  EXPECT_EQ(reconstruct_freshness(0, 1), 1u);
  EXPECT_EQ(reconstruct_freshness(0, 0), 256u) << "never the last one again";
  EXPECT_EQ(reconstruct_freshness(0x1FF, 0x00), 0x200u);
  EXPECT_EQ(reconstruct_freshness(0x1FF, 0xFF), 0x2FFu);
  EXPECT_EQ(reconstruct_freshness(0x123456, 0x57), 0x123457u);
  EXPECT_EQ(reconstruct_freshness(0x123456, 0x56), 0x123556u);
  EXPECT_FALSE(reconstruct_freshness(kFreshnessMax, 0x00)) << "spent: a new key and a new freshness file";
  EXPECT_FALSE(reconstruct_freshness(0xFFFF00, 0x00));
  EXPECT_EQ(reconstruct_freshness(0xFFFF00, 0xFF), kFreshnessMax);
}

TEST(CommandMac, KeysAre32HexDigits) {
  EXPECT_TRUE(parse_command_key(kRfcKey));
  EXPECT_TRUE(parse_command_key("2B7E151628AED2A6ABF7158809CF4F3C"));
  EXPECT_FALSE(parse_command_key("2b7e151628aed2a6abf7158809cf4f3"));
  EXPECT_FALSE(parse_command_key("2b7e151628aed2a6abf7158809cf4f3c0"));
  EXPECT_FALSE(parse_command_key("2b7e151628aed2a6abf7158809cf4f3g"));
  EXPECT_FALSE(parse_command_key(""));
}

TEST(CommandMac, EqualsThePythonExampleOnRandomCommands) {
  // docs/examples/anglegw_command.py builds the frame with python3-cryptography's CMAC.
  const unsigned seed = 1313;
  std::printf("seed %u\n", seed);
  std::mt19937 random(seed);
  const Shipped shipped;
  for (int i = 0; i < 12; ++i) {
    std::string key_hex;
    for (int k = 0; k < 16; ++k) key_hex += hex(std::array<std::uint8_t, 1>{static_cast<std::uint8_t>(random())}.data(), 1);
    auto created = CommandAuthenticator::create(*parse_command_key(key_hex));
    ASSERT_TRUE(created);
    const int sensor = 1 + static_cast<int>(random() % 2);
    const auto command = static_cast<std::uint8_t>(1 + random() % 4);
    const auto sequence = static_cast<std::uint8_t>(random());
    const std::uint32_t freshness = random() % (kFreshnessMax + 1);
    const char* names[] = {"nop", "set-zero", "clear-zero", "reset-online", "save"};
    std::string printed;
    const int rc = test::shell("/usr/bin/python3 " + (test::source_dir() / "docs" / "examples" / "anglegw_command.py").string() +
                                   " --print-frame --key-hex " + key_hex + " --sensor " + std::to_string(sensor) +
                                   " --sequence " + std::to_string(sequence) + " --freshness " +
                                   std::to_string(freshness) + " " + names[command],
                               &printed);
    ASSERT_EQ(rc, 0) << "python3-cryptography missing? (vcan-scripts/install-deps.sh)";
    const Frame frame = sealed_command(*shipped.roles[sensor - 1], created.value(), command, sequence, freshness);
    EXPECT_EQ(printed, hex(frame.data.data(), frame.length) + "\n")
        << "key " << key_hex << " sensor " << sensor << " command " << int{command} << " freshness " << freshness;
  }
}

}  // namespace
}  // namespace anglegw::protocol
