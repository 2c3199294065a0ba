// Message roles: defaults for the shipped DBC, clear failures for missing names, bindings
// (gain/offset/invert, magnitude, sign-magnitude, coarse+fine), and production frames emulated
// from the configs/ examples that decode under opendbc's DBCs with valid counter and
// checksum (checked by implementations written here).

#include "anglegw/protocol/roles.hpp"

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/signal_range.hpp"
#include "test_paths.hpp"

namespace {

namespace dbc = anglegw::dbc;
using namespace anglegw::protocol;  // NOLINT(google-build-using-namespace)

// --- loading --------------------------------------------------------------------------------

struct LoadedDbc {
  std::string name;
  dbc::Database database;
  std::unique_ptr<dbc::Codec> codec;
  [[nodiscard]] DbcSource source() const { return {name, &database, codec.get()}; }
};

std::unique_ptr<LoadedDbc> load(const std::filesystem::path& path, std::string name) {
  auto db = dbc::load_file(path);
  if (!db) {
    ADD_FAILURE() << db.error().to_string();
    return nullptr;
  }
  auto out = std::make_unique<LoadedDbc>();
  out->name = std::move(name);
  out->database = std::move(db).value();
  out->codec = std::make_unique<dbc::Codec>(out->database);
  return out;
}

const LoadedDbc& shipped() {
  static const std::unique_ptr<LoadedDbc> dbc_ =
      load(anglegw::test::source_dir() / "dbc" / "anglegw.dbc", "anglegw.dbc");
  return *dbc_;
}

ResolvedRoles resolve_or_fail(const RoleMap& map, const std::vector<DbcSource>& sources) {
  auto r = ResolvedRoles::resolve(map, sources);
  if (!r) {
    ADD_FAILURE() << r.error();
    return ResolvedRoles::resolve(empty_role_map(), sources).value();
  }
  return std::move(r).value();
}

ResolvedRoles default_roles(int sensor = 1) {
  return resolve_or_fail(default_role_map(sensor), {shipped().source()});
}

std::string resolve_error(const RoleMap& map, const std::vector<DbcSource>& sources) {
  auto r = ResolvedRoles::resolve(map, sources);
  return r ? std::string("(resolved)") : r.error().message;
}

// Decodes one signal of `payload` by name with the dbc codec (independent of the role code).
double decode_by_name(const dbc::MessageCodec& mc, std::span<const std::uint8_t> payload,
                      const std::string& name) {
  const auto index = mc.message().find_signal(name);
  if (index < 0) {
    ADD_FAILURE() << "no signal " << name;
    return NAN;
  }
  std::vector<dbc::DecodedSignal> out(mc.signal_count());
  mc.decode(payload, out);
  const auto& d = out[static_cast<std::size_t>(index)];
  EXPECT_TRUE(d.present) << name;
  return d.physical.as_double();
}

// --- independent checksums ------------------------------------------------------------------

std::uint8_t bitwise_crc8h2f(const std::vector<std::uint8_t>& data) {
  unsigned reg = 0xFF;
  for (std::uint8_t byte : data) {
    reg ^= byte;
    for (int i = 0; i < 8; ++i) {
      reg = (reg & 0x80u) != 0 ? ((reg << 1) ^ 0x2Fu) & 0xFFu : (reg << 1) & 0xFFu;
    }
  }
  return static_cast<std::uint8_t>(reg ^ 0xFFu);
}

// VW MQB / AUTOSAR Profile 2 for LWI_01: bytes 1..7, then the data id 0x86 (same for all counters).
std::uint8_t vw_lwi01_checksum(std::span<const std::uint8_t> p) {
  std::vector<std::uint8_t> data(p.begin() + 1, p.end());
  data.push_back(0x86);
  return bitwise_crc8h2f(data);
}

// Hyundai SAS11: XOR of all nibbles of bytes 0..4 except the checksum (high nibble of byte 4).
std::uint8_t hyundai_sas11_checksum(std::span<const std::uint8_t> p) {
  unsigned x = 0;
  for (std::size_t i = 0; i < 5; ++i) {
    x ^= p[i] & 0x0Fu;
    if (i != 4) {
      x ^= p[i] >> 4;
    }
  }
  return static_cast<std::uint8_t>(x);
}

// --- the configs/ examples, read the way the gateway reads [sensor.roles] / [sensor.e2e] --

struct ConfigExample {
  RoleMap map;
  std::vector<std::unique_ptr<LoadedDbc>> dbcs;  // referenced DBCs, loaded
  std::vector<DbcSource> sources;                // shipped first
};

ConfigExample load_example(const std::string& file) {
  ConfigExample ex;
  const auto path = anglegw::test::source_dir() / "configs" / file;
  toml::table root;
  try {
    root = toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    ADD_FAILURE() << path << ": " << e.description();
    return ex;
  }
  const auto* sensors = root["sensor"].as_array();
  if (sensors == nullptr || sensors->empty() || !sensors->front().is_table()) {
    ADD_FAILURE() << path << ": no [[sensor]]";
    return ex;
  }
  const auto& sensor = *sensors->front().as_table();
  const int number = static_cast<int>(sensor["number"].value_or(std::int64_t{1}));
  ex.map = default_role_map(number);
  for (const char* section : {"roles", "e2e"}) {
    const auto* table = sensor[section].as_table();
    if (table == nullptr) {
      continue;
    }
    for (const auto& [key, node] : *table) {
      const auto text = node.value<std::string>();
      if (!text) {
        ADD_FAILURE() << path << ": " << section << "." << key.str() << " is not a string";
        continue;
      }
      const auto applied = std::string_view(section) == "roles" ? apply_role_spec(ex.map, key.str(), *text)
                                                                : apply_e2e_spec(ex.map, key.str(), *text);
      if (!applied) {
        ADD_FAILURE() << path << ": " << applied.error();
      }
    }
  }
  ex.sources.push_back(shipped().source());
  for (const auto& name : referenced_dbcs(ex.map)) {
    // Relative paths are the config file's folder's (configs/ reaches dbc/opendbc/ by ../dbc/).
    auto loaded = load((path.parent_path() / name).lexically_normal(), name);
    if (!loaded) {
      continue;
    }
    ex.sources.push_back(loaded->source());
    ex.dbcs.push_back(std::move(loaded));
  }
  return ex;
}

// --- names ----------------------------------------------------------------------------------

TEST(roles, names_round_trip) {
  for (std::size_t i = 0; i < kRoleCount; ++i) {
    const auto role = static_cast<Role>(i);
    EXPECT_EQ(parse_role(to_string(role)), role) << to_string(role);
    EXPECT_FALSE(default_signal(role).empty());
  }
  for (std::size_t i = 0; i < kMessageSlotCount; ++i) {
    const auto slot = static_cast<MessageSlot>(i);
    EXPECT_EQ(parse_message_slot(to_string(slot)), slot);
  }
  for (auto kind : {BindingKind::kDirect, BindingKind::kMagnitude, BindingKind::kSignMagnitude,
                    BindingKind::kCoarseFine}) {
    EXPECT_EQ(parse_binding_kind(to_string(kind)), kind);
  }
  EXPECT_EQ(to_string(Role::kRawX), "raw_x");
  EXPECT_EQ(to_string(Role::kAngleValid), "angle_valid");
  EXPECT_EQ(slot_of(Role::kReferenceAngle), MessageSlot::kReference);
  EXPECT_TRUE(is_flag(Role::kTurnUnknown));
  EXPECT_FALSE(is_flag(Role::kAngle));
  EXPECT_EQ(default_message(MessageSlot::kSensorRaw, 2), "SENSOR_RAW_2");
  EXPECT_FALSE(parse_role("crc"));
}

// --- defaults on the shipped DBC -------------------------------------------------------------

TEST(roles, default_map_resolves_against_the_shipped_dbc_for_both_sensors) {
  for (int sensor : {1, 2}) {
    const ResolvedRoles roles = default_roles(sensor);
    const std::uint32_t k = static_cast<std::uint32_t>(sensor - 1);
    const std::array<std::pair<MessageSlot, std::uint32_t>, 7> ids{{{MessageSlot::kSensorRaw, 0x0A0},
                                                                    {MessageSlot::kAngleOut, 0x0B0},
                                                                    {MessageSlot::kReference, 0x0C0},
                                                                    {MessageSlot::kGwStatus, 0x300},
                                                                    {MessageSlot::kCalibParams, 0x310},
                                                                    {MessageSlot::kCalibCmd, 0x6C0},
                                                                    {MessageSlot::kCalibAck, 0x6C8}}};
    for (const auto& [slot, id] : ids) {
      const BoundMessage* m = roles.message(slot);
      ASSERT_NE(m, nullptr) << to_string(slot);
      EXPECT_EQ(m->id, id + k) << to_string(slot);
      EXPECT_EQ(m->e2e.algorithm, E2eAlgorithm::kCrc8H2f);
      EXPECT_EQ(m->e2e.checksum, (ByteField{0, 0, 8}));
      EXPECT_EQ(m->e2e.counter, (ByteField{1, 0, 4}));
      EXPECT_EQ(m->e2e.length, m->length);
      EXPECT_EQ(roles.find(id + k, false), m);
    }
    EXPECT_EQ(roles.message(MessageSlot::kSensorRaw)->e2e.data_id, 0x10 + k);
    EXPECT_EQ(roles.message(MessageSlot::kAngleOut)->e2e.data_id, 0x30 + k);
    EXPECT_EQ(roles.message(MessageSlot::kCalibCmd)->e2e.data_id, 0x60 + k);
    for (std::size_t i = 0; i < kRoleCount; ++i) {
      EXPECT_TRUE(roles.bound(static_cast<Role>(i)));
    }
    EXPECT_EQ(roles.find(0x123, false), nullptr);
    EXPECT_EQ(roles.find(0x0A0 + k, true), nullptr);  // extended 0xA0 is another message
  }
}

TEST(roles, missing_names_fail_with_the_name_in_the_message) {
  const std::vector<DbcSource> sources{shipped().source()};
  RoleMap map = default_role_map();
  map[MessageSlot::kSensorRaw].message = "SENSOR_RAW_9";
  std::string e = resolve_error(map, sources);
  EXPECT_NE(e.find("sensor_raw"), std::string::npos) << e;
  EXPECT_NE(e.find("'SENSOR_RAW_9' not found"), std::string::npos) << e;
  EXPECT_NE(e.find("anglegw.dbc"), std::string::npos) << e;

  map = default_role_map();
  map[Role::kRawX].signal = "X_RAW_TYPO";
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("role raw_x: signal 'X_RAW_TYPO' not found in message 'SENSOR_RAW'"), std::string::npos)
      << e;

  map = default_role_map();
  map[MessageSlot::kAngleOut].counter = "CNT";
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("counter signal 'CNT' not found"), std::string::npos) << e;

  map = default_role_map();
  map[Role::kAngle].kind = BindingKind::kSignMagnitude;
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("needs aux_signal"), std::string::npos) << e;
  map[Role::kAngle].aux_signal = "ANGLE_SIGN";
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("aux signal 'ANGLE_SIGN' not found"), std::string::npos) << e;

  map = default_role_map();
  map[MessageSlot::kReference].dbc = "other.dbc";
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("no loaded dbc named 'other.dbc'"), std::string::npos) << e;

  map = default_role_map();
  map[MessageSlot::kReference].message.clear();
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("role reference_angle"), std::string::npos) << e;
  EXPECT_NE(e.find("has no message"), std::string::npos) << e;
  clear_slot_roles(map, MessageSlot::kReference);
  EXPECT_TRUE(ResolvedRoles::resolve(map, sources));

  map = default_role_map();
  map[MessageSlot::kCalibCmd].algorithm = E2eAlgorithm::kNone;
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("E2E algorithm is none"), std::string::npos) << e;

  map = default_role_map();
  map[MessageSlot::kSensorRaw].checksum = "X_RAW";  // 16 bits: not a one-byte field
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("within one byte"), std::string::npos) << e;

  map = default_role_map();
  map[Role::kAngleValid].gain = 2.0;
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("flag"), std::string::npos) << e;

  map = default_role_map();
  map[Role::kAngle].gain = 0.0;
  e = resolve_error(map, sources);
  EXPECT_NE(e.find("gain"), std::string::npos) << e;

  EXPECT_FALSE(ResolvedRoles::resolve(default_role_map(), {}));
}

TEST(roles, sensor_raw_round_trip_through_the_codec_with_e2e) {
  const ResolvedRoles roles = default_roles();
  const BoundMessage& m = *roles.message(MessageSlot::kSensorRaw);
  Frame frame;
  ASSERT_TRUE(roles.prepare(MessageSlot::kSensorRaw, frame));
  EXPECT_EQ(frame.id, 0x0A0u);
  EXPECT_EQ(frame.length, 8);
  EXPECT_FALSE(frame.extended);
  EXPECT_EQ(roles.write(Role::kRawX, -1234.0, frame.payload()), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kRawY, 32767.0, frame.payload()), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kTemperature, 85.25, frame.payload()), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kSensorStatus, 3.0, frame.payload()), WriteStatus::kOk);
  E2eSealer sealer(m.e2e, 7);
  EXPECT_EQ(sealer.seal(frame.payload()), 7);

  // Independent view: the dbc codec and a bitwise CRC.
  EXPECT_EQ(decode_by_name(*m.codec, frame.payload(), "X_RAW"), -1234.0);
  EXPECT_EQ(decode_by_name(*m.codec, frame.payload(), "Y_RAW"), 32767.0);
  EXPECT_NEAR(decode_by_name(*m.codec, frame.payload(), "TEMPERATURE"), 85.25, 1e-9);
  EXPECT_EQ(decode_by_name(*m.codec, frame.payload(), "COUNTER"), 7.0);
  std::vector<std::uint8_t> crc_input(frame.data.begin() + 1, frame.data.begin() + 8);
  crc_input.push_back(0x10);
  EXPECT_EQ(frame.data[0], bitwise_crc8h2f(crc_input));

  E2eChecker checker(m.e2e);
  EXPECT_EQ(checker.check(frame).status, E2eStatus::kInitial);
  EXPECT_EQ(roles.read(Role::kRawX, frame.payload()), -1234.0);
  EXPECT_EQ(roles.read(Role::kRawY, frame.payload()), 32767.0);
  EXPECT_NEAR(*roles.read(Role::kTemperature, frame.payload()), 85.25, 1e-9);
  EXPECT_EQ(roles.read(Role::kSensorStatus, frame.payload()), 3.0);
  // Roles of another slot are not in this message's view, and short payloads read nothing.
  EXPECT_FALSE(roles.read(Role::kRawX, frame.payload().first(3)));
}

TEST(roles, angle_out_flags_values_and_saturation) {
  const ResolvedRoles roles = default_roles();
  std::array<std::uint8_t, 8> p{};
  ASSERT_EQ(roles.prepare(MessageSlot::kAngleOut, p), 8u);
  EXPECT_EQ(roles.write(Role::kAngle, -1234.5678, p), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kAngleRate, 1999.94, p), WriteStatus::kOk);
  for (Role flag : {Role::kAngleValid, Role::kCalibrated, Role::kTurnUnknown}) {
    EXPECT_EQ(roles.write(flag, true, p), WriteStatus::kOk);
  }
  EXPECT_EQ(roles.write(Role::kInputError, false, p), WriteStatus::kOk);
  EXPECT_NEAR(*roles.read(Role::kAngle, p), -1234.5678, 0.00025);
  EXPECT_NEAR(*roles.read(Role::kAngleRate, p), 1999.9, 1e-9);
  EXPECT_EQ(roles.read(Role::kAngleValid, p), 1.0);
  EXPECT_EQ(roles.read(Role::kCalibrated, p), 1.0);
  EXPECT_EQ(roles.read(Role::kOnlineActive, p), 0.0);
  EXPECT_EQ(roles.read(Role::kInputError, p), 0.0);
  EXPECT_EQ(roles.read(Role::kTurnUnknown, p), 1.0);

  EXPECT_EQ(roles.write(Role::kAngle, 5000.0, p), WriteStatus::kSaturated);
  EXPECT_NEAR(*roles.read(Role::kAngle, p), 4194.3035, 1e-9);
  EXPECT_EQ(roles.write(Role::kAngle, -5000.0, p), WriteStatus::kSaturated);
  EXPECT_NEAR(*roles.read(Role::kAngle, p), -4194.304, 1e-9);
  EXPECT_EQ(roles.write(Role::kAngle, NAN, p), WriteStatus::kNotANumber);
  EXPECT_EQ(roles.write(Role::kAngle, 1.0, std::span(p).first(4)), WriteStatus::kBadPayload);
  // Flag bits are independent of the angle bits.
  EXPECT_EQ(roles.read(Role::kAngleValid, p), 1.0);
}

TEST(roles, multiplexed_status_and_float_parameter_pages) {
  const ResolvedRoles roles = default_roles();
  std::array<std::uint8_t, 8> p{};
  roles.prepare(MessageSlot::kGwStatus, p);
  EXPECT_EQ(roles.write(Role::kStatusPage, 3.0, p), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kRejCrc, 1234.0, p), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kRejRepeated, 70000.0, p), WriteStatus::kSaturated);  // 16-bit counter
  EXPECT_EQ(roles.read(Role::kRejCrc, p), 1234.0);
  EXPECT_EQ(roles.read(Role::kRejRepeated, p), 65535.0);
  EXPECT_FALSE(roles.read(Role::kRxFrames, p)) << "page 1 signal read on page 3";
  EXPECT_EQ(roles.read(Role::kStatusPage, p), 3.0);

  roles.prepare(MessageSlot::kCalibParams, p);
  EXPECT_EQ(roles.write(Role::kCalibPage, 4.0, p), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kParamsCalibSource, 1.0, p), WriteStatus::kOk);
  EXPECT_EQ(roles.write(Role::kPhaseShift, -1.2345, p), WriteStatus::kOk);
  EXPECT_EQ(*roles.read(Role::kPhaseShift, p), static_cast<double>(-1.2345f));
  EXPECT_FALSE(roles.read(Role::kOffsetX, p));
  EXPECT_EQ(roles.read(Role::kParamsCalibSource, p), 1.0);
}

TEST(roles, calib_command_and_ack) {
  const ResolvedRoles roles = default_roles(2);
  Frame cmd;
  roles.prepare(MessageSlot::kCalibCmd, cmd);
  EXPECT_EQ(cmd.id, 0x6C1u);
  EXPECT_EQ(cmd.length, 8);
  roles.write(Role::kCommand, 1.0, cmd.payload());
  roles.write(Role::kCommandSequence, 200.0, cmd.payload());
  roles.write(Role::kCommandFreshness, 52.0, cmd.payload());
  roles.write(Role::kCommandMac, static_cast<double>(0xC0FFEE), cmd.payload());
  EXPECT_EQ(cmd.data[4], 0x34);
  EXPECT_EQ(cmd.data[5], 0xEE) << "MAC bytes 5..7: the CMAC's first three bytes in order";
  EXPECT_EQ(cmd.data[6], 0xFF);
  EXPECT_EQ(cmd.data[7], 0xC0);
  E2eSealer(roles.message(MessageSlot::kCalibCmd)->e2e).seal(cmd.payload());
  E2eChecker checker(roles.message(MessageSlot::kCalibCmd)->e2e);
  EXPECT_TRUE(checker.check(cmd).accepted());
  EXPECT_EQ(roles.read(Role::kCommand, cmd.payload()), 1.0);
  EXPECT_EQ(roles.read(Role::kCommandSequence, cmd.payload()), 200.0);
  EXPECT_EQ(roles.read(Role::kCommandMac, cmd.payload()), static_cast<double>(0xC0FFEE));
  Frame ack;
  roles.prepare(MessageSlot::kCalibAck, ack);
  EXPECT_EQ(ack.length, 8);
  roles.write(Role::kAckFreshness, static_cast<double>(0xABCDEF), ack.payload());
  EXPECT_EQ(ack.data[5], 0xEF) << "FRESHNESS: 24 bits, Intel, bytes 5..7";
  EXPECT_EQ(ack.data[7], 0xAB);
  // Sensor 1's CALIB_CMD checker refuses sensor 2's command (different DataID).
  const ResolvedRoles one = default_roles(1);
  E2eChecker wrong(one.message(MessageSlot::kCalibCmd)->e2e);
  EXPECT_EQ(wrong.check(cmd).status, E2eStatus::kCrcError);
}

TEST(roles, gain_offset_and_invert) {
  RoleMap map = default_role_map();
  map[Role::kRawX].gain = 0.5;
  map[Role::kRawX].offset = 100.0;
  map[Role::kRawX].invert = true;
  map[Role::kAngleValid].invert = true;  // e.g. a "value invalid" bit
  const ResolvedRoles roles = resolve_or_fail(map, {shipped().source()});
  std::array<std::uint8_t, 8> p{};
  roles.prepare(MessageSlot::kSensorRaw, p);
  // role = -(0.5 * dbc + 100)  <=>  dbc = (-role - 100) / 0.5
  EXPECT_EQ(roles.write(Role::kRawX, -300.0, p), WriteStatus::kOk);
  const auto* mc = roles.message(MessageSlot::kSensorRaw)->codec;
  EXPECT_EQ(decode_by_name(*mc, p, "X_RAW"), 400.0);
  EXPECT_EQ(roles.read(Role::kRawX, p), -300.0);

  roles.prepare(MessageSlot::kAngleOut, p);
  roles.write(Role::kAngleValid, true, p);
  EXPECT_EQ(decode_by_name(*roles.message(MessageSlot::kAngleOut)->codec, p, "ANGLE_VALID"), 0.0);
  EXPECT_EQ(roles.read(Role::kAngleValid, p), 1.0);
}

// Flags are written through the codec's inline insert of the raw bits resolve() took from it:
// byte for byte what the codec writes (strict, else clamped and kSaturated), for Intel and Motorola flags of 1 to 3 bits, a
// flag spanning two bytes, one whose range excludes 1, a short and an FD message, inverted or not.
constexpr std::string_view kFlagDbc = R"(VERSION ""
BU_: GW
BO_ 256 FLAGS_OUT: 8 GW
 SG_ VALID_MOTOROLA : 7|1@0+ (1,0) [0|1] "" GW
 SG_ STATE_MOTOROLA : 13|3@0+ (1,0) [0|7] "" GW
 SG_ SPANNING : 23|2@1+ (1,0) [0|3] "" GW
 SG_ NEVER_ONE : 30|1@1+ (1,0) [0|0.5] "" GW
 SG_ ANGLE : 32|20@1- (0.01,0) [-5000|5000] "deg" GW
 SG_ RATE_MOTOROLA : 55|10@0- (0.5,-3) [-1000|1000] "deg/s" GW
 SG_ LAST_BYTE : 56|1@1+ (1,0) [0|1] "" GW
BO_ 257 SHORT_OUT: 3 GW
 SG_ FLAG_A : 17|1@1+ (1,0) [0|1] "" GW
 SG_ FLAG_B : 0|2@0+ (1,0) [0|3] "" GW
BO_ 258 LONG_OUT: 16 GW
 SG_ FLAG_FAR : 121|1@1+ (1,0) [0|1] "" GW
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","","","","","","","","","","","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 258 14;
)";

// kFlagDbc parsed, as "flags.dbc" (nullptr, with a test failure, when it does not parse).
std::unique_ptr<LoadedDbc> flag_dbc() {
  auto db = dbc::parse_string(kFlagDbc);
  if (!db) {
    ADD_FAILURE() << db.error().to_string();
    return nullptr;
  }
  auto loaded = std::make_unique<LoadedDbc>();
  loaded->name = "flags.dbc";
  loaded->database = std::move(db).value();
  loaded->codec = std::make_unique<dbc::Codec>(loaded->database);
  return loaded;
}

// The codec's own write of a value, as roles.cpp's put() does it: strict, else clamped.
WriteStatus codec_write(const dbc::MessageCodec& mc, std::size_t index, double value,
                             std::span<std::uint8_t> payload) {
  dbc::EncodeOptions strict;
  strict.range = dbc::RangePolicy::kError;
  const auto v = dbc::EncodeValue::physical(value);
  const dbc::EncodeResult r = mc.encode_signal(index, v, payload, strict);
  if (r.ok()) {
    return WriteStatus::kOk;
  }
  EXPECT_EQ(r.status, dbc::EncodeStatus::kOutOfRange);
  dbc::EncodeOptions clamp;
  clamp.range = dbc::RangePolicy::kClamp;
  EXPECT_TRUE(mc.encode_signal(index, v, payload, clamp).ok());
  return WriteStatus::kSaturated;
}

TEST(roles, flag_writes_match_the_codec_byte_for_byte) {
  const auto loaded = flag_dbc();
  ASSERT_TRUE(loaded);
  const LoadedDbc& custom = *loaded;

  struct Case {
    std::string message;
    MessageSlot slot;
    std::vector<std::pair<Role, std::string>> flags;  // role -> signal
  };
  const std::vector<Case> cases{
      {"FLAGS_OUT", MessageSlot::kAngleOut,
       {{Role::kAngleValid, "VALID_MOTOROLA"},
        {Role::kTurnUnknown, "STATE_MOTOROLA"},
        {Role::kSignalFault, "SPANNING"},
        {Role::kInputStale, "NEVER_ONE"},
        {Role::kInputError, "LAST_BYTE"}}},
      {"SHORT_OUT", MessageSlot::kAngleOut, {{Role::kAngleValid, "FLAG_A"}, {Role::kCalibrated, "FLAG_B"}}},
      {"LONG_OUT", MessageSlot::kAngleOut, {{Role::kOnlineActive, "FLAG_FAR"}}},
  };
  std::mt19937 random(20261214);
  for (const Case& c : cases) {
    for (const bool invert : {false, true}) {
      RoleMap map = default_role_map();
      clear_slot_roles(map, c.slot);
      map[c.slot] = MessageRoleConfig{};
      map[c.slot].dbc = custom.name;
      map[c.slot].message = c.message;
      map[c.slot].algorithm = E2eAlgorithm::kNone;
      for (const auto& [role, signal] : c.flags) {
        map[role].signal = signal;
        map[role].invert = invert;
      }
      const ResolvedRoles roles = resolve_or_fail(map, {shipped().source(), custom.source()});
      const BoundMessage* bound = roles.message(c.slot);
      ASSERT_NE(bound, nullptr);
      ASSERT_EQ(bound->message->name, c.message);
      for (const auto& [role, signal] : c.flags) {
        EXPECT_TRUE(roles.single_signal(role)) << c.message << "." << signal << " takes the general path";
      }
      const std::size_t length = bound->length;
      for (int trial = 0; trial < 200; ++trial) {
        std::array<std::uint8_t, kMaxFdLength> by_roles{};
        for (std::size_t i = 0; i < length; ++i) by_roles[i] = static_cast<std::uint8_t>(random());
        if (trial == 0) std::fill_n(by_roles.begin(), length, std::uint8_t{0});
        if (trial == 1) std::fill_n(by_roles.begin(), length, std::uint8_t{0xFF});
        std::array<std::uint8_t, kMaxFdLength> by_codec = by_roles;
        for (const auto& [role, signal] : c.flags) {
          const bool value = (random() & 1u) != 0;
          const auto index = static_cast<std::size_t>(bound->message->find_signal(signal));
          const WriteStatus expected = codec_write(*bound->codec, index, (value != invert) ? 1.0 : 0.0,
                                                        std::span(by_codec).first(length));
          EXPECT_EQ(roles.write(role, value, std::span(by_roles).first(length)), expected)
              << c.message << "." << signal << " = " << value << (invert ? " (inverted)" : "");
          ASSERT_EQ(by_roles, by_codec) << c.message << "." << signal << " = " << value << ", trial " << trial;
          if (expected == WriteStatus::kOk) {
            EXPECT_EQ(roles.read(role, std::span(by_roles).first(length)), value ? 1.0 : 0.0)
                << c.message << "." << signal;
          }
        }
      }
      // The checks before the pattern still apply.
      std::array<std::uint8_t, kMaxFdLength> p{};
      const Role first = c.flags.front().first;
      EXPECT_EQ(roles.write(first, NAN, std::span(p).first(length)), WriteStatus::kNotANumber);
      EXPECT_EQ(roles.write(first, true, std::span(p).first(length - 1)), WriteStatus::kBadPayload);
      EXPECT_EQ(roles.write(Role::kAngleRate, true, std::span(p).first(length)), WriteStatus::kUnbound);
    }
  }
  // The shipped ANGLE_OUT: TURN_UNKNOWN is bit 18, and only that bit moves.
  std::array<std::uint8_t, 8> p{};
  const ResolvedRoles roles = default_roles();
  roles.prepare(MessageSlot::kAngleOut, p);
  const std::array<std::uint8_t, 8> start = p;
  EXPECT_EQ(roles.write(Role::kTurnUnknown, true, p), WriteStatus::kOk);
  std::array<std::uint8_t, 8> expected = start;
  expected[2] = static_cast<std::uint8_t>(expected[2] | 0x04);
  EXPECT_EQ(p, expected);
}

TEST(roles, single_signal_reads_and_writes_match_the_codec) {
  const auto loaded = flag_dbc();
  ASSERT_TRUE(loaded);
  const LoadedDbc& custom = *loaded;
  for (const BindingKind kind : {BindingKind::kDirect, BindingKind::kMagnitude}) {
    RoleMap map = default_role_map();
    clear_slot_roles(map, MessageSlot::kAngleOut);
    map[MessageSlot::kAngleOut] = MessageRoleConfig{};
    map[MessageSlot::kAngleOut].dbc = custom.name;
    map[MessageSlot::kAngleOut].message = "FLAGS_OUT";
    map[MessageSlot::kAngleOut].algorithm = E2eAlgorithm::kNone;
    map[Role::kAngle].signal = "ANGLE";
    map[Role::kAngleRate].signal = "RATE_MOTOROLA";
    map[Role::kAngleRate].kind = kind;
    map[Role::kAngleRate].gain = -2.0;  // role = -2 * dbc + 1
    map[Role::kAngleRate].offset = 1.0;
    const ResolvedRoles roles = resolve_or_fail(map, {shipped().source(), custom.source()});
    ASSERT_TRUE(roles.single_signal(Role::kAngle));
    ASSERT_TRUE(roles.single_signal(Role::kAngleRate));
    const BoundMessage* bound = roles.message(MessageSlot::kAngleOut);
    ASSERT_NE(bound, nullptr);
    const auto& mc = *bound->codec;
    std::mt19937 random(1214);
    std::uniform_real_distribution<double> angle(-6000.0, 6000.0);  // beyond the range too
    std::uniform_real_distribution<double> rate(-600.0, 600.0);     // beyond the raw bits' range too
    for (int trial = 0; trial < 2000; ++trial) {
      std::array<std::uint8_t, 8> by_roles{};
      for (auto& byte : by_roles) byte = static_cast<std::uint8_t>(random());
      std::array<std::uint8_t, 8> by_codec = by_roles;
      const double a = trial == 0 ? NAN : angle(random);
      const double r = rate(random);
      const double r_dbc = (r - 1.0) / -2.0;
      EXPECT_EQ(roles.write(Role::kAngle, a, by_roles),
                std::isnan(a) ? WriteStatus::kNotANumber
                              : codec_write(mc, static_cast<std::size_t>(mc.message().find_signal("ANGLE")), a,
                                                 by_codec));
      EXPECT_EQ(roles.write(Role::kAngleRate, r, by_roles),
                codec_write(mc, static_cast<std::size_t>(mc.message().find_signal("RATE_MOTOROLA")),
                                 kind == BindingKind::kMagnitude ? std::fabs(r_dbc) : r_dbc, by_codec));
      ASSERT_EQ(by_roles, by_codec) << "angle " << a << ", rate " << r;
      // Reads: the codec's physical value through the binding, on random payloads as well.
      for (auto& byte : by_codec) byte = static_cast<std::uint8_t>(random());
      for (const auto& payload : {by_roles, by_codec}) {
        EXPECT_EQ(roles.read(Role::kAngle, payload), decode_by_name(mc, payload, "ANGLE"));
        EXPECT_EQ(roles.read(Role::kAngleRate, payload), -2.0 * decode_by_name(mc, payload, "RATE_MOTOROLA") + 1.0);
      }
    }
    // A short payload holds no signal: nullopt, as the codec says.
    const std::array<std::uint8_t, 8> full{};
    EXPECT_FALSE(roles.read(Role::kAngle, std::span(full).first(6)));
    EXPECT_TRUE(roles.read(Role::kAngle, std::span(full).first(7)));
  }
  // The shipped frame-path roles are all single signals; a float is too, read through the
  // codec's general path (their reads still check the branch where multiplexed).
  const ResolvedRoles shipped_roles = default_roles();
  for (Role role : {Role::kRawX, Role::kRawY, Role::kTemperature, Role::kSensorStatus, Role::kAngle,
                    Role::kAngleRate, Role::kAngleValid, Role::kCalibrated, Role::kOnlineActive,
                    Role::kSignalFault, Role::kInputStale, Role::kInputError, Role::kTurnUnknown,
                    Role::kCommand, Role::kCommandSequence, Role::kAckResult}) {
    EXPECT_TRUE(shipped_roles.single_signal(role)) << to_string(role);
  }
  EXPECT_TRUE(shipped_roles.single_signal(Role::kPhaseShift)) << "a float signal is one signal too";
}

// The frame writer's payload and statuses equal those of write() role by role: one-signal Intel
// and Motorola fields with a binding gain, flags (inverted too), values out of range and NaN, a
// sign-magnitude binding (codec path) in the middle, and messages shorter and longer than 8 bytes
// (not held in a register).
TEST(roles, frame_writer_matches_role_by_role_writes) {
  const auto loaded = flag_dbc();
  ASSERT_TRUE(loaded);
  const LoadedDbc& custom = *loaded;
  struct Case {
    std::string message;
    std::vector<std::pair<Role, std::string>> bindings;  // role -> signal
    bool sign_magnitude_angle = false;
  };
  const std::vector<Case> cases{
      {"FLAGS_OUT",
       {{Role::kAngle, "ANGLE"},
        {Role::kAngleRate, "RATE_MOTOROLA"},
        {Role::kAngleValid, "VALID_MOTOROLA"},
        {Role::kTurnUnknown, "STATE_MOTOROLA"},
        {Role::kSignalFault, "SPANNING"},
        {Role::kInputStale, "NEVER_ONE"},
        {Role::kInputError, "LAST_BYTE"}}},
      {"FLAGS_OUT",
       {{Role::kAngle, "ANGLE"}, {Role::kAngleRate, "RATE_MOTOROLA"}, {Role::kAngleValid, "VALID_MOTOROLA"}},
       true},
      {"SHORT_OUT", {{Role::kAngleValid, "FLAG_A"}, {Role::kCalibrated, "FLAG_B"}}},
      {"LONG_OUT", {{Role::kOnlineActive, "FLAG_FAR"}}},
  };
  constexpr unsigned kSeed = 20261214;
  std::mt19937 random(kSeed);
  std::uniform_real_distribution<double> wide(-6000.0, 6000.0);  // beyond ANGLE's and the rate's range too
  for (const Case& c : cases) {
    for (const bool invert : {false, true}) {
      RoleMap map = default_role_map();
      clear_slot_roles(map, MessageSlot::kAngleOut);
      map[MessageSlot::kAngleOut] = MessageRoleConfig{};
      map[MessageSlot::kAngleOut].dbc = custom.name;
      map[MessageSlot::kAngleOut].message = c.message;
      map[MessageSlot::kAngleOut].algorithm = E2eAlgorithm::kNone;
      for (const auto& [role, signal] : c.bindings) {
        map[role].signal = signal;
        map[role].invert = invert && role != Role::kAngle;
      }
      map[Role::kAngleRate].gain = -2.0;
      map[Role::kAngleRate].offset = 1.0;
      if (c.sign_magnitude_angle) {
        map[Role::kAngle].kind = BindingKind::kSignMagnitude;
        map[Role::kAngle].aux_signal = "LAST_BYTE";
      }
      const ResolvedRoles roles = resolve_or_fail(map, {shipped().source(), custom.source()});
      const BoundMessage* bound = roles.message(MessageSlot::kAngleOut);
      ASSERT_NE(bound, nullptr);
      const std::size_t length = bound->length;
      if (c.sign_magnitude_angle) {
        ASSERT_FALSE(roles.single_signal(Role::kAngle));
      }
      for (int trial = 0; trial < 500; ++trial) {
        std::array<std::uint8_t, kMaxFdLength> by_write{};
        for (std::size_t i = 0; i < length; ++i) by_write[i] = static_cast<std::uint8_t>(random());
        std::array<std::uint8_t, kMaxFdLength> by_composer = by_write;
        std::vector<std::pair<Role, std::string>> order = c.bindings;
        std::shuffle(order.begin(), order.end(), random);
        ResolvedRoles::FrameWriter composer(roles, MessageSlot::kAngleOut, std::span(by_composer).first(length));
        for (const auto& [role, signal] : order) {
          const bool flag = role != Role::kAngle && role != Role::kAngleRate;
          const double value = trial % 50 == 0 ? NAN : (flag ? static_cast<double>(random() & 1u) : wide(random));
          const WriteStatus expected = roles.write(role, value, std::span(by_write).first(length));
          EXPECT_EQ(composer.write(role, value), expected)
              << c.message << "." << signal << " = " << value << ", trial " << trial << ", seed " << kSeed;
        }
        composer.finish();
        ASSERT_EQ(by_composer, by_write) << c.message << ", trial " << trial << ", seed " << kSeed;
      }
    }
  }
  // The shipped ANGLE_OUT is held in a register: every frame-path role is one signal.
  const ResolvedRoles shipped_roles = default_roles();
  std::array<std::uint8_t, 8> by_write{}, by_composer{};
  shipped_roles.prepare(MessageSlot::kAngleOut, by_write);
  by_composer = by_write;
  ResolvedRoles::FrameWriter composer(shipped_roles, MessageSlot::kAngleOut, by_composer);
  for (const auto& [role, value] : std::vector<std::pair<Role, double>>{{Role::kAngle, -1234.56},
                                                                        {Role::kAngleRate, 98.7},
                                                                        {Role::kAngleValid, 1.0},
                                                                        {Role::kTurnUnknown, 1.0},
                                                                        {Role::kSignalFault, 0.0}}) {
    EXPECT_EQ(composer.write(role, value), shipped_roles.write(role, value, by_write)) << to_string(role);
  }
  composer.finish();
  EXPECT_EQ(by_composer, by_write);
}

// --- text specs ----------------------------------------------------------------------------

TEST(roles, role_specs_switch_messages_and_reject_nonsense) {
  RoleMap map = default_role_map();
  ASSERT_TRUE(apply_role_spec(map, "angle", "LWI_01.LWI_Lenkradwinkel sign=LWI_VZ_Lenkradwinkel"));
  EXPECT_EQ(map[MessageSlot::kAngleOut].message, "LWI_01");
  EXPECT_TRUE(map[MessageSlot::kAngleOut].counter.empty()) << "anglegw.dbc's COUNTER must not linger";
  EXPECT_EQ(map[MessageSlot::kAngleOut].algorithm, E2eAlgorithm::kNone);
  EXPECT_TRUE(map[Role::kAngleValid].signal.empty()) << "default ANGLE_VALID must not linger";
  EXPECT_EQ(map[Role::kAngle].signal, "LWI_Lenkradwinkel");
  EXPECT_EQ(map[Role::kAngle].kind, BindingKind::kSignMagnitude);
  EXPECT_EQ(map[Role::kAngle].aux_signal, "LWI_VZ_Lenkradwinkel");
  EXPECT_TRUE(map[Role::kAngle].sign_negative);
  EXPECT_EQ(map[Role::kRawX].signal, "X_RAW") << "other slots keep their defaults";

  ASSERT_TRUE(apply_role_spec(map, "angle_rate", "LWI_Lenkradw_Geschw sign_positive=LWI_VZ_Lenkradw_Geschw"));
  EXPECT_FALSE(map[Role::kAngleRate].sign_negative);
  ASSERT_TRUE(apply_role_spec(map, "angle_out_counter", "LWI_01.COUNTER"));
  ASSERT_TRUE(apply_role_spec(map, "angle_out.checksum", "CHECKSUM"));
  EXPECT_EQ(map[MessageSlot::kAngleOut].counter, "COUNTER");
  EXPECT_EQ(map[MessageSlot::kAngleOut].checksum, "CHECKSUM");
  EXPECT_EQ(map[Role::kAngle].signal, "LWI_Lenkradwinkel") << "same message: no reset";

  const auto conflict = apply_role_spec(map, "angle_valid", "SAS11.SAS_Stat");
  ASSERT_FALSE(conflict);
  EXPECT_NE(conflict.error().message.find("already bound to message 'LWI_01'"), std::string::npos)
      << conflict.error();

  ASSERT_TRUE(apply_role_spec(map, "raw_x", "X_RAW gain=0.25 offset=-3 invert"));
  EXPECT_EQ(map[Role::kRawX].gain, 0.25);
  EXPECT_EQ(map[Role::kRawX].offset, -3.0);
  EXPECT_TRUE(map[Role::kRawX].invert);
  ASSERT_TRUE(apply_role_spec(map, "temperature", "none"));
  EXPECT_TRUE(map[Role::kTemperature].signal.empty());
  ASSERT_TRUE(apply_role_spec(map, "reference_message", ""));
  EXPECT_TRUE(map[MessageSlot::kReference].message.empty());
  EXPECT_TRUE(map[Role::kReferenceAngle].signal.empty());

  for (const auto& [key, spec] :
       std::vector<std::pair<std::string, std::string>>{{"angel", "ANGLE"},
                                                        {"angle", "ANGLE gain=abc"},
                                                        {"angle", "ANGLE sign"},
                                                        {"angle", "ANGLE wobble"},
                                                        {"angle", "A.B.C"},
                                                        {"sensor_raw_bogus", "X"},
                                                        {"angle_out_counter", "A B"}}) {
    RoleMap fresh = default_role_map();
    const auto r = apply_role_spec(fresh, key, spec);
    EXPECT_FALSE(r) << key << " = " << spec;
    if (!r) {
      EXPECT_NE(r.error().message.find("roles." + key), std::string::npos) << r.error();
    }
  }
}

TEST(roles, e2e_specs) {
  RoleMap map = default_role_map();
  ASSERT_TRUE(apply_e2e_spec(map, "angle_out", "autosar_p2 data_id=0x86"));
  EXPECT_EQ(map[MessageSlot::kAngleOut].algorithm, E2eAlgorithm::kAutosarP2);
  EXPECT_EQ(map[MessageSlot::kAngleOut].data_id, 0x86);
  EXPECT_TRUE(map[MessageSlot::kAngleOut].e2e_configured);
  ASSERT_TRUE(apply_e2e_spec(map, "SENSOR_RAW", "crc8_sae_j1850 no_data_id max_delta=5 timeout_ms=3.5"));
  const auto& raw = map[MessageSlot::kSensorRaw];
  EXPECT_EQ(raw.algorithm, E2eAlgorithm::kCrc8SaeJ1850);
  EXPECT_FALSE(raw.append_data_id);
  EXPECT_EQ(raw.max_delta, 5);
  EXPECT_EQ(raw.timeout_ns, 3'500'000);
  ASSERT_TRUE(
      apply_e2e_spec(map, "reference", "autosar_p2 data_id_list=1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,0xF0"));
  EXPECT_EQ((*map[MessageSlot::kReference].data_id_list)[15], 0xF0);
  EXPECT_EQ((*map[MessageSlot::kReference].data_id_list)[0], 1);

  // E2E configured first survives the slot switching to another message afterwards.
  ASSERT_TRUE(apply_role_spec(map, "angle", "LWI_01.LWI_Lenkradwinkel"));
  EXPECT_EQ(map[MessageSlot::kAngleOut].algorithm, E2eAlgorithm::kAutosarP2);

  for (const auto& [key, spec] :
       std::vector<std::pair<std::string, std::string>>{{"angle_out", "crc32"},
                                                        {"nowhere", "none"},
                                                        {"angle_out", "crc8h2f data_id=300"},
                                                        {"angle_out", "autosar_p2 data_id_list=1,2,3"},
                                                        {"angle_out", "none max_delta=0"},
                                                        {"angle_out", ""},
                                                        {"angle_out", "crc8h2f loud"}}) {
    RoleMap fresh = default_role_map();
    EXPECT_FALSE(apply_e2e_spec(fresh, key, spec)) << key << " = " << spec;
  }
  EXPECT_TRUE(referenced_dbcs(map).empty());
  map[MessageSlot::kAngleOut].dbc = "vw.dbc";
  EXPECT_EQ(referenced_dbcs(map), std::vector<std::string>{"vw.dbc"});
}

// --- production frames under opendbc DBCs ---------------------------------------------------

struct AngleSample {
  double angle_deg;
  double rate_deg_s;
};
const std::vector<AngleSample>& samples() {
  static const std::vector<AngleSample> s{
      {0.0, 0.0},       {0.1, 4.0},      {-0.1, -4.0},      {12.3, 100.0},  {-12.3, -100.0},  {45.6, 250.0},
      {-90.04, 300.0},  {179.95, 500.0}, {-359.9, -1000.0}, {540.2, 40.0},  {-720.7, -20.0},  {789.9, 0.0},
      {-799.9, 1015.9}, {3.14159, 2.7},  {-0.04, -1.0},     {100.05, 60.0}, {-250.25, -75.5}, {33.3, 33.3},
  };
  return s;
}

TEST(roles_opendbc, hyundai_sas11_frames_decode_to_the_angle_with_valid_counter_and_checksum) {
  ConfigExample ex = load_example("roles-hyundai-sas11.toml");
  ASSERT_EQ(ex.sources.size(), 2u);
  const ResolvedRoles roles = resolve_or_fail(ex.map, ex.sources);
  const BoundMessage* out = roles.message(MessageSlot::kAngleOut);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(out->id, 688u);
  EXPECT_EQ(out->length, 5);
  EXPECT_EQ(out->e2e.algorithm, E2eAlgorithm::kHyundaiSas11);
  EXPECT_FALSE(roles.bound(Role::kAngleValid));
  EXPECT_EQ(roles.message(MessageSlot::kSensorRaw)->id, 0x0A0u) << "input stays on anglegw.dbc";

  const dbc::MessageCodec* sas11 = ex.dbcs.front()->codec->find(688, false);
  ASSERT_NE(sas11, nullptr);
  E2eSealer sealer(out->e2e, 13);
  E2eChecker checker(out->e2e);
  unsigned expected_counter = 13;
  for (int round = 0; round < 2; ++round) {
    for (const auto& s : samples()) {
      Frame frame;
      ASSERT_TRUE(roles.prepare(MessageSlot::kAngleOut, frame));
      ASSERT_EQ(frame.id, 688u);
      ASSERT_EQ(frame.length, 5);
      EXPECT_EQ(roles.write(Role::kAngle, s.angle_deg, frame.payload()), WriteStatus::kOk) << s.angle_deg;
      EXPECT_EQ(roles.write(Role::kAngleRate, s.rate_deg_s, frame.payload()), WriteStatus::kOk)
          << s.rate_deg_s;
      EXPECT_EQ(roles.write(Role::kAngleValid, true, frame.payload()), WriteStatus::kUnbound);
      sealer.seal(frame.payload());

      const auto p = frame.payload();
      EXPECT_NEAR(decode_by_name(*sas11, p, "SAS_Angle"), s.angle_deg, 0.05 + 1e-9) << s.angle_deg;
      EXPECT_NEAR(decode_by_name(*sas11, p, "SAS_Speed"), std::fabs(s.rate_deg_s), 2.0 + 1e-9)
          << s.rate_deg_s;
      EXPECT_EQ(decode_by_name(*sas11, p, "MsgCount"), static_cast<double>(expected_counter));
      EXPECT_EQ(decode_by_name(*sas11, p, "CheckSum"), static_cast<double>(hyundai_sas11_checksum(p)));
      EXPECT_EQ(decode_by_name(*sas11, p, "SAS_Stat"), 0.0);
      EXPECT_TRUE(checker.check(frame).accepted());
      EXPECT_NEAR(*roles.read(Role::kAngle, p), s.angle_deg, 0.05 + 1e-9);
      expected_counter = (expected_counter + 1) % 16;
    }
  }
  EXPECT_EQ(checker.counters().rejected(), 0u);
  EXPECT_EQ(checker.counters().ok, 2 * samples().size() - 1);

  // A corrupted frame fails the independent checksum and the checker.
  Frame frame;
  roles.prepare(MessageSlot::kAngleOut, frame);
  roles.write(Role::kAngle, 10.0, frame.payload());
  sealer.seal(frame.payload());
  frame.data[1] ^= 0x10;
  EXPECT_NE(decode_by_name(*sas11, frame.payload(), "CheckSum"),
            static_cast<double>(hyundai_sas11_checksum(frame.payload())));
  EXPECT_EQ(checker.check(frame).status, E2eStatus::kCrcError);
}

TEST(roles_opendbc, vw_lwi01_frames_decode_to_the_angle_with_valid_counter_and_checksum) {
  ConfigExample ex = load_example("roles-vw-lwi01.toml");
  ASSERT_EQ(ex.sources.size(), 2u);
  const ResolvedRoles roles = resolve_or_fail(ex.map, ex.sources);
  const BoundMessage* out = roles.message(MessageSlot::kAngleOut);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(out->id, 134u);
  EXPECT_EQ(out->length, 8);
  EXPECT_EQ(out->e2e.algorithm, E2eAlgorithm::kAutosarP2);
  for (std::uint8_t id : out->e2e.data_id_list) {
    EXPECT_EQ(id, 0x86);
  }

  const dbc::MessageCodec* lwi = ex.dbcs.front()->codec->find(134, false);
  ASSERT_NE(lwi, nullptr);
  E2eSealer sealer(out->e2e);
  E2eChecker checker(out->e2e);
  unsigned expected_counter = 0;
  for (int round = 0; round < 2; ++round) {
    for (const auto& s : samples()) {
      const bool valid = (expected_counter % 3) != 0;
      Frame frame;
      ASSERT_TRUE(roles.prepare(MessageSlot::kAngleOut, frame));
      ASSERT_EQ(frame.id, 134u);
      EXPECT_EQ(roles.write(Role::kAngle, s.angle_deg, frame.payload()), WriteStatus::kOk) << s.angle_deg;
      EXPECT_EQ(roles.write(Role::kAngleRate, s.rate_deg_s, frame.payload()), WriteStatus::kOk)
          << s.rate_deg_s;
      EXPECT_EQ(roles.write(Role::kAngleValid, valid, frame.payload()), WriteStatus::kOk);
      sealer.seal(frame.payload());

      const auto p = frame.payload();
      const double magnitude = decode_by_name(*lwi, p, "LWI_Lenkradwinkel");
      const double sign = decode_by_name(*lwi, p, "LWI_VZ_Lenkradwinkel");
      const double decoded = sign != 0.0 ? -magnitude : magnitude;
      EXPECT_NEAR(decoded, s.angle_deg, 0.05 + 1e-9) << s.angle_deg;
      if (std::fabs(s.angle_deg) >= 0.05) {
        EXPECT_EQ(sign != 0.0, s.angle_deg < 0) << s.angle_deg;
      }
      if (magnitude == 0.0) {
        EXPECT_EQ(sign, 0.0) << "no negative zero";
      }
      const double rate = decode_by_name(*lwi, p, "LWI_Lenkradw_Geschw") *
                          (decode_by_name(*lwi, p, "LWI_VZ_Lenkradw_Geschw") != 0.0 ? -1.0 : 1.0);
      EXPECT_NEAR(rate, s.rate_deg_s, 2.5 + 1e-9) << s.rate_deg_s;
      EXPECT_EQ(decode_by_name(*lwi, p, "LWI_QBit_Lenkradwinkel"), valid ? 0.0 : 1.0);
      EXPECT_EQ(decode_by_name(*lwi, p, "COUNTER"), static_cast<double>(expected_counter));
      EXPECT_EQ(decode_by_name(*lwi, p, "CHECKSUM"), static_cast<double>(vw_lwi01_checksum(p)));
      EXPECT_TRUE(checker.check(frame).accepted());
      EXPECT_NEAR(*roles.read(Role::kAngle, p), s.angle_deg, 0.05 + 1e-9);
      EXPECT_EQ(roles.read(Role::kAngleValid, p), valid ? 1.0 : 0.0);
      expected_counter = (expected_counter + 1) % 16;
    }
  }
  EXPECT_EQ(checker.counters().rejected(), 0u);

  // Beyond LWI_Lenkradwinkel's 800 deg: clamped and reported.
  Frame frame;
  roles.prepare(MessageSlot::kAngleOut, frame);
  EXPECT_EQ(roles.write(Role::kAngle, -900.0, frame.payload()), WriteStatus::kSaturated);
  EXPECT_NEAR(*roles.read(Role::kAngle, frame.payload()), -800.0, 1e-9);
}

TEST(roles_opendbc, vw_lwi01_recorded_frames_read_through_the_sign_magnitude_binding) {
  ConfigExample ex = load_example("roles-vw-lwi01.toml");
  const ResolvedRoles roles = resolve_or_fail(ex.map, ex.sources);
  const BoundMessage* out = roles.message(MessageSlot::kAngleOut);
  ASSERT_NE(out, nullptr);
  // A recorded LWI_01 frame: angle bytes 0x12a2be -> magnitude 0x2be = 70.2 deg, sign bit set.
  const std::array<std::uint8_t, 8> recorded{0x03, 0x03, 0xbe, 0xa2, 0x12, 0x00, 0x00, 0x00};
  EXPECT_NEAR(*roles.read(Role::kAngle, recorded), -70.2, 1e-9);
  E2eChecker checker(out->e2e);
  EXPECT_EQ(checker.check(recorded).status, E2eStatus::kInitial);
  EXPECT_EQ(out->key(), (FrameKey{134, false}));
}

TEST(roles_opendbc, toyota_coarse_plus_fine_angle) {
  ConfigExample ex = load_example("roles-toyota-steer-angle.toml");
  const ResolvedRoles roles = resolve_or_fail(ex.map, ex.sources);
  const BoundMessage* out = roles.message(MessageSlot::kAngleOut);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(out->id, 37u);
  EXPECT_EQ(out->e2e.algorithm, E2eAlgorithm::kNone);
  const dbc::MessageCodec* steer = ex.dbcs.front()->codec->find(37, false);
  ASSERT_NE(steer, nullptr);
  for (const auto& s : samples()) {
    if (std::fabs(s.angle_deg) > 499.0) {
      continue;  // STEER_ANGLE covers +-500 deg
    }
    Frame frame;
    roles.prepare(MessageSlot::kAngleOut, frame);
    EXPECT_EQ(roles.write(Role::kAngle, s.angle_deg, frame.payload()), WriteStatus::kOk) << s.angle_deg;
    EXPECT_EQ(roles.write(Role::kAngleRate, s.rate_deg_s, frame.payload()), WriteStatus::kOk);
    const double coarse = decode_by_name(*steer, frame.payload(), "STEER_ANGLE");
    const double fine = decode_by_name(*steer, frame.payload(), "STEER_FRACTION");
    EXPECT_NEAR(std::remainder(coarse, 1.5), 0.0, 1e-9) << "coarse is a multiple of 1.5 deg";
    EXPECT_LE(std::fabs(fine), 0.7 + 1e-9);
    // Fine resolution 0.1 deg; at the +-0.75 edge the fine range clips to +-0.7.
    EXPECT_NEAR(coarse + fine, s.angle_deg, 0.1 + 1e-9) << s.angle_deg;
    EXPECT_NEAR(*roles.read(Role::kAngle, frame.payload()), coarse + fine, 1e-9);
    EXPECT_NEAR(decode_by_name(*steer, frame.payload(), "STEER_RATE"), s.rate_deg_s, 0.5 + 1e-9);
  }
}

}  // namespace

// The ADC rails the saturation check uses: the DBC signal's [min|max], else what its bits hold,
// through the binding's gain and offset.
TEST(roles, readable_range_is_the_signal_range_through_the_binding) {
  const ResolvedRoles roles = default_roles(1);
  const auto x = readable_range(roles, Role::kRawX);
  ASSERT_TRUE(x.has_value());
  EXPECT_DOUBLE_EQ(x->min, -32768.0);
  EXPECT_DOUBLE_EQ(x->max, 32767.0);
  EXPECT_FALSE(readable_range(resolve_or_fail(empty_role_map(), {shipped().source()}), Role::kRawX).has_value());

  static constexpr const char* kAdcDbc = R"(VERSION ""
BU_: ECU GW
BO_ 160 SENSOR_RAW: 8 ECU
 SG_ CRC : 0|8@1+ (1,0) [0|255] "" GW
 SG_ COUNTER : 8|4@1+ (1,0) [0|15] "" GW
 SG_ X_RAW : 16|12@1+ (1,-2048) [0|0] "counts" GW
 SG_ Y_RAW : 32|16@1- (0.5,0) [-1000|1000] "counts" GW
)";
  auto db = dbc::parse_string(kAdcDbc);
  ASSERT_TRUE(db) << db.error().to_string();
  const dbc::Codec codec(*db);
  RoleMap map = empty_role_map();
  ASSERT_TRUE(apply_role_spec(map, "sensor_raw_message", "SENSOR_RAW"));
  ASSERT_TRUE(apply_role_spec(map, "raw_x", "X_RAW"));
  ASSERT_TRUE(apply_role_spec(map, "raw_y", "Y_RAW gain=2 offset=10"));
  const ResolvedRoles adc = resolve_or_fail(map, {DbcSource{"adc.dbc", &*db, &codec}});
  const auto ax = readable_range(adc, Role::kRawX), ay = readable_range(adc, Role::kRawY);
  ASSERT_TRUE(ax && ay);
  EXPECT_DOUBLE_EQ(ax->min, -2048.0);  // [0|0]: the 12 bits, offset −2048
  EXPECT_DOUBLE_EQ(ax->max, 2047.0);
  EXPECT_DOUBLE_EQ(ay->min, -1990.0);  // declared [−1000|1000], then ×2 + 10
  EXPECT_DOUBLE_EQ(ay->max, 2010.0);
}
