// The shipped dbc/anglegw.dbc: loads cleanly in our parser and in python3-canmatrix, and has
// the layout, comments, attributes and E2E fields the gateway relies on.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/roles.hpp"
#include "test_paths.hpp"

namespace {

namespace dbc = anglegw::dbc;
namespace protocol = anglegw::protocol;

std::filesystem::path shipped_dbc() {
  return anglegw::test::source_dir() / "dbc" / "anglegw.dbc";
}

const dbc::Database& database() {
  static const dbc::Database db = [] {
    dbc::ParseOptions strict;
    strict.strict = true;
    auto loaded = dbc::load_file(shipped_dbc(), strict);
    if (!loaded) {
      ADD_FAILURE() << loaded.error().to_string();
      return dbc::Database{};
    }
    return std::move(loaded).value();
  }();
  return db;
}

const dbc::Message& message(const std::string& name) {
  const dbc::Message* m = database().find_message(name);
  if (m == nullptr) {
    ADD_FAILURE() << "message " << name << " missing";
    static const dbc::Message empty;
    return empty;
  }
  return *m;
}

const dbc::Signal& signal(const dbc::Message& m, const std::string& name) {
  const auto i = m.find_signal(name);
  if (i < 0) {
    ADD_FAILURE() << m.name << "." << name << " missing";
    static const dbc::Signal empty;
    return empty;
  }
  return m.signals[static_cast<std::size_t>(i)];
}

struct Expected {
  std::string name;
  std::uint32_t id;
  std::uint32_t length;
  std::string sender;
  std::optional<std::uint32_t> cycle_ms;
};

const std::vector<Expected>& expected_messages() {
  static const std::vector<Expected> list{
      {"SENSOR_RAW", 0x0A0, 8, "SENSOR_ECU", 1},        {"ANGLE_OUT", 0x0B0, 8, "GATEWAY", 10},
      {"REF_ANGLE", 0x0C0, 6, "REFERENCE", 10},         {"GW_STATUS", 0x300, 8, "GATEWAY", 100},
      {"CALIB_PARAMS", 0x310, 8, "GATEWAY", 100},       {"CALIB_CMD", 0x6C0, 8, "TESTER", std::nullopt},
      {"CALIB_ACK", 0x6C8, 8, "GATEWAY", std::nullopt},
  };
  return list;
}

TEST(anglegw_dbc, loads_strictly_without_warnings_in_our_parser) {
  dbc::ParseOptions strict;
  strict.strict = true;
  auto db = dbc::load_file(shipped_dbc(), strict);
  ASSERT_TRUE(db) << db.error().to_string();
  for (const auto& w : db->warnings) {
    ADD_FAILURE() << w.to_string();
  }
  EXPECT_EQ(db->messages.size(), 14u);
  std::set<std::string> nodes;
  for (const auto& n : db->nodes) {
    nodes.insert(n.name);
  }
  EXPECT_EQ(nodes, (std::set<std::string>{"SENSOR_ECU", "REFERENCE", "GATEWAY", "TESTER"}));
}

TEST(anglegw_dbc, loads_without_warnings_in_canmatrix) {
  const auto script = anglegw::test::source_dir() / "tests" / "unit" / "protocol" / "check_dbc_canmatrix.py";
  // Debian's python3-canmatrix lives with the system interpreter; a pyenv/venv python3 on PATH
  // may not see it.
  const std::string python = std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string command = python + " '" + script.string() + "' '" + shipped_dbc().string() + "' 14 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr) << command;
  std::string output;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) {
    output += buffer;
  }
  const int status = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status)) << command;
  const int rc = WEXITSTATUS(status);
  if (rc == 77) {
    GTEST_SKIP() << "python3-canmatrix not installed (vcan-scripts/install-deps.sh): " << output;
  }
  EXPECT_EQ(rc, 0) << output;
  EXPECT_NE(output.find("no warnings"), std::string::npos) << output;
}

TEST(anglegw_dbc, messages_ids_lengths_senders_and_cycle_times_for_both_sensors) {
  std::set<std::uint32_t> ids;
  for (const auto& e : expected_messages()) {
    for (int sensor : {1, 2}) {
      const std::string name = sensor == 1 ? e.name : e.name + "_2";
      const dbc::Message& m = message(name);
      EXPECT_EQ(m.id, e.id + static_cast<std::uint32_t>(sensor - 1)) << name;
      EXPECT_FALSE(m.extended) << name;
      EXPECT_EQ(m.length, e.length) << name;
      ASSERT_EQ(m.senders.size(), 1u) << name;
      EXPECT_EQ(m.senders.front(), e.sender) << name;
      if (e.cycle_ms) {
        EXPECT_EQ(m.cycle_time_ms.value_or(0), *e.cycle_ms) << name;
      } else {
        EXPECT_EQ(m.cycle_time_ms.value_or(0), 0u) << name << " is event-driven";
      }
      ids.insert(m.id);
    }
  }
  EXPECT_EQ(ids.size(), 14u);
}

TEST(anglegw_dbc, every_message_and_signal_has_a_comment_and_units_where_physical) {
  for (const auto& m : database().messages) {
    EXPECT_FALSE(m.comment.empty()) << m.name;
    for (const auto& s : m.signals) {
      EXPECT_FALSE(s.comment.empty()) << m.name << "." << s.name;
      const bool scaled = s.factor != 1.0 || s.offset != 0.0 || s.is_float();
      if (scaled) {
        EXPECT_FALSE(s.unit.empty()) << m.name << "." << s.name << " is scaled but has no unit";
      }
    }
  }
  EXPECT_EQ(signal(message("ANGLE_OUT"), "ANGLE").unit, "deg");
  EXPECT_EQ(signal(message("ANGLE_OUT"), "ANGLE_RATE").unit, "deg/s");
  EXPECT_EQ(signal(message("SENSOR_RAW"), "TEMPERATURE").unit, "degC");
}

TEST(anglegw_dbc, data_ids_are_defined_and_unique) {
  const auto* def = database().find_definition("DataID", dbc::AttributeObject::kMessage);
  ASSERT_NE(def, nullptr);
  EXPECT_EQ(def->type, dbc::AttributeType::kInt);
  EXPECT_EQ(def->minimum, 0);
  EXPECT_EQ(def->maximum, 255);
  std::set<std::int64_t> seen;
  for (const auto& m : database().messages) {
    ASSERT_NE(dbc::find_attribute(m.attributes, "DataID"), nullptr) << m.name << " has no explicit DataID";
    const auto id = dbc::attribute_as_int(*database().attribute(m, "DataID"));
    ASSERT_TRUE(id) << m.name;
    EXPECT_TRUE(seen.insert(*id).second) << m.name << " reuses DataID " << *id;
  }
  EXPECT_EQ(dbc::attribute_as_int(*database().attribute(message("SENSOR_RAW"), "DataID")), 0x10);
  EXPECT_EQ(dbc::attribute_as_int(*database().attribute(message("SENSOR_RAW_2"), "DataID")), 0x11);
}

TEST(anglegw_dbc, every_message_carries_crc_in_byte_0_and_counter_in_byte_1) {
  for (const auto& m : database().messages) {
    const auto crc = protocol::byte_field_of(signal(m, "CRC"));
    const auto counter = protocol::byte_field_of(signal(m, "COUNTER"));
    ASSERT_TRUE(crc && counter) << m.name;
    EXPECT_EQ(*crc, (protocol::ByteField{0, 0, 8})) << m.name;
    EXPECT_EQ(*counter, (protocol::ByteField{1, 0, 4})) << m.name;
    EXPECT_FALSE(signal(m, "CRC").is_signed);
  }
}

TEST(anglegw_dbc, resolutions_and_ranges_meet_the_requirements) {
  const auto& angle = signal(message("ANGLE_OUT"), "ANGLE");
  EXPECT_TRUE(angle.is_signed);
  EXPECT_LE(angle.factor, 0.001);
  const double angle_max = (std::ldexp(1.0, static_cast<int>(angle.length) - 1) - 1) * angle.factor;
  EXPECT_GE(angle_max, 2000.0);
  EXPECT_GE(angle.maximum, 2000.0);
  EXPECT_LE(angle.minimum, -2000.0);

  const auto& rate = signal(message("ANGLE_OUT"), "ANGLE_RATE");
  EXPECT_TRUE(rate.is_signed);
  EXPECT_LE(rate.factor, 0.1);
  EXPECT_GE(rate.maximum, 2000.0);
  EXPECT_LE(rate.minimum, -2000.0);

  const auto& ref = signal(message("REF_ANGLE"), "REF_ANGLE");
  EXPECT_FALSE(ref.is_signed);
  EXPECT_LE(ref.factor, 0.0001);
  EXPECT_GE((std::ldexp(1.0, static_cast<int>(ref.length)) - 1) * ref.factor, 360.0);

  for (const char* name : {"X_RAW", "Y_RAW"}) {
    const auto& s = signal(message("SENSOR_RAW"), name);
    EXPECT_TRUE(s.is_signed) << name;
    EXPECT_EQ(s.length, 16u) << name;
    EXPECT_EQ(s.factor, 1.0) << name;
  }
  for (const char* flag : {"ANGLE_VALID", "CALIBRATED", "ONLINE_ACTIVE", "SIGNAL_FAULT", "INPUT_STALE",
                           "INPUT_ERROR", "TURN_UNKNOWN"}) {
    EXPECT_EQ(signal(message("ANGLE_OUT"), flag).length, 1u) << flag;
  }
  EXPECT_EQ(signal(message("REF_ANGLE"), "REF_IN_POSITION").length, 1u);
}

TEST(anglegw_dbc, calib_params_pages_are_float32_signals_under_one_multiplexer) {
  const auto& m = message("CALIB_PARAMS");
  EXPECT_TRUE(m.is_multiplexed());
  const auto mux = m.find_signal("CALIB_PAGE");
  ASSERT_GE(mux, 0);
  EXPECT_TRUE(m.signals[static_cast<std::size_t>(mux)].is_multiplexer);
  std::set<std::uint64_t> pages;
  for (const char* name : {"OFFSET_X", "OFFSET_Y", "AMPLITUDE_X", "AMPLITUDE_Y", "PHASE_SHIFT", "ZERO_OFFSET",
                           "SET_TEMPERATURE"}) {
    const auto& s = signal(m, name);
    EXPECT_EQ(s.value_type, dbc::ValueType::kFloat32) << name;
    EXPECT_EQ(s.multiplexer, mux) << name;
    ASSERT_EQ(s.multiplexer_values.size(), 1u) << name;
    pages.insert(s.multiplexer_values.front().low);
  }
  EXPECT_EQ(pages.size(), 7u);
  const auto& status = message("GW_STATUS");
  EXPECT_TRUE(status.is_multiplexed());
  EXPECT_GE(signal(status, "UPTIME").multiplexer, 0);
}

TEST(anglegw_dbc, value_tables_name_commands_results_and_sources) {
  const auto& cmd = signal(message("CALIB_CMD"), "COMMAND");
  for (const char* name : {"SET_ZERO", "CLEAR_ZERO", "RESET_ONLINE", "SAVE"}) {
    EXPECT_TRUE(cmd.choice_value(name)) << name;
  }
  const auto& result = signal(message("CALIB_ACK"), "RESULT");
  EXPECT_EQ(result.choice_value("DONE"), 0);
  EXPECT_TRUE(result.choice_value("REFUSED_RATE_TOO_HIGH"));
  const auto& source = signal(message("GW_STATUS"), "CALIB_SOURCE");
  for (const char* name : {"NONE", "EOL", "EOL_ONLINE", "ONLINE"}) {
    EXPECT_TRUE(source.choice_value(name)) << name;
  }
  EXPECT_TRUE(signal(message("SENSOR_RAW"), "SENSOR_STATUS").choice_value("MAGNET_LOSS"));
}

TEST(anglegw_dbc, sensor_2_messages_mirror_sensor_1) {
  for (const auto& e : expected_messages()) {
    const auto& one = message(e.name);
    const auto& two = message(e.name + "_2");
    ASSERT_EQ(one.signals.size(), two.signals.size()) << e.name;
    for (std::size_t i = 0; i < one.signals.size(); ++i) {
      const auto& a = one.signals[i];
      const auto& b = two.signals[i];
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.start_bit, b.start_bit) << a.name;
      EXPECT_EQ(a.length, b.length) << a.name;
      EXPECT_EQ(a.factor, b.factor) << a.name;
      EXPECT_EQ(a.is_signed, b.is_signed) << a.name;
      EXPECT_EQ(a.value_type, b.value_type) << a.name;
      EXPECT_EQ(a.multiplexer_values.size(), b.multiplexer_values.size()) << a.name;
    }
  }
}

TEST(anglegw_dbc, no_two_signals_of_one_branch_share_a_bit) {
  for (const auto& m : database().messages) {
    // Group signals by (multiplexer index, selecting value); always-present ones join every group.
    std::set<std::uint64_t> branches{~std::uint64_t{0}};
    for (const auto& s : m.signals) {
      for (const auto& r : s.multiplexer_values) {
        branches.insert(r.low);
      }
    }
    for (std::uint64_t branch : branches) {
      std::uint64_t used = 0;
      for (const auto& s : m.signals) {
        const bool always = s.multiplexer < 0;
        const bool selected = !s.multiplexer_values.empty() && s.multiplexer_values.front().low == branch;
        if (!always && !selected) {
          continue;
        }
        ASSERT_EQ(s.byte_order, dbc::ByteOrder::kLittleEndian) << m.name << "." << s.name;
        ASSERT_LE(s.start_bit + s.length, m.length * 8) << m.name << "." << s.name << " beyond the payload";
        const std::uint64_t bits = (s.length == 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << s.length) - 1))
                                   << s.start_bit;
        EXPECT_EQ(used & bits, 0u) << m.name << "." << s.name << " overlaps (branch " << branch << ")";
        used |= bits;
      }
    }
  }
}

TEST(anglegw_dbc, sealed_angle_out_decodes_with_valid_crc) {
  const dbc::Codec codec(database());
  const auto* mc = codec.find(0x0B0, false);
  ASSERT_NE(mc, nullptr);
  std::vector<dbc::EncodeValue> in(mc->signal_count());
  const auto& msg = mc->message();
  in[static_cast<std::size_t>(msg.find_signal("ANGLE"))] = dbc::EncodeValue::physical(-1234.5675);
  in[static_cast<std::size_t>(msg.find_signal("ANGLE_RATE"))] = dbc::EncodeValue::physical(-1999.9);
  in[static_cast<std::size_t>(msg.find_signal("ANGLE_VALID"))] = dbc::EncodeValue::physical(1.0);
  dbc::EncodeOptions options;
  options.missing = dbc::MissingPolicy::kStartValue;
  std::array<std::uint8_t, 8> payload{};
  ASSERT_TRUE(mc->encode(in, payload, options).ok());
  protocol::E2eConfig e2e;
  e2e.data_id = 0x30;
  protocol::seal(e2e, payload, 9);
  EXPECT_TRUE(protocol::checksum_ok(e2e, payload));
  std::vector<dbc::DecodedSignal> out(mc->signal_count());
  ASSERT_TRUE(mc->decode(payload, out).complete());
  EXPECT_NEAR(out[static_cast<std::size_t>(msg.find_signal("ANGLE"))].physical.as_double(), -1234.5675,
              0.00025);
  EXPECT_NEAR(out[static_cast<std::size_t>(msg.find_signal("ANGLE_RATE"))].physical.as_double(), -1999.9,
              0.05);
  EXPECT_EQ(out[static_cast<std::size_t>(msg.find_signal("COUNTER"))].physical.as_double(), 9.0);
}

}  // namespace
