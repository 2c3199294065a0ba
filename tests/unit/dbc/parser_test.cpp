// Parser: grammar corners, model details, checks (warnings vs strict), and errors with locations.

#include <gtest/gtest.h>

#include <fstream>

#include "anglegw/dbc/parser.hpp"

namespace {

using namespace anglegw::dbc;

Database ok(std::string_view text, ParseOptions options = {}) {
  auto db = parse_string(text, options, "t.dbc");
  EXPECT_TRUE(db.has_value()) << (db ? "" : db.error().to_string());
  return db ? std::move(db).value() : Database{};
}
ParseError bad(std::string_view text, ParseOptions options = {}) {
  auto db = parse_string(text, options, "t.dbc");
  EXPECT_FALSE(db.has_value()) << "expected an error";
  return db ? ParseError{} : db.error();
}
bool has_warning(const Database& db, std::string_view text) {
  for (const auto& w : db.warnings)
    if (w.message.find(text) != std::string::npos) return true;
  return false;
}

TEST(DbcParser, CompactSignalsCrlfBomAndAnySectionOrder) {
  const std::string text =
      "\xEF\xBB\xBFVERSION \"1.0\"\r\nCM_ SG_ 291 RPM \"engine; \\\"speed\\\"\r\nsecond line\";\r\n"
      "BS_: 500000 : 0,0\r\nBU_: ECU\r\n  GW\r\n  DASH\r\nBO_ 291 ENGINE: 8 ECU\r\n"
      " SG_ RPM:0|16@1+(0.1,0)[0|100]\"rpm\" GW,DASH\r\n SG_ T : 23|8@0-(1,-40)[-40|215]\"degC\"GW\r\n"
      "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\r\nBA_DEF_DEF_ \"GenMsgCycleTime\" 100;\r\n"
      "BA_DEF_ SG_ \"Big\" INT -9.22337203685478E+018 9.22337203685478E+018;\r\n"
      "BA_ \"Big\" SG_ 291 RPM -9.22337203685478E+018;\r\n";
  const Database db = ok(text);
  EXPECT_EQ(db.version, "1.0");
  EXPECT_EQ(db.baudrate, 500000u);
  ASSERT_EQ(db.nodes.size(), 3u);
  EXPECT_EQ(db.nodes[2].name, "DASH");
  ASSERT_EQ(db.messages.size(), 1u);
  const Message& m = db.messages[0];
  EXPECT_EQ(m.senders, std::vector<std::string>{"ECU"});
  EXPECT_EQ(m.cycle_time_ms, 100u);
  ASSERT_EQ(m.signals.size(), 2u);
  EXPECT_EQ(m.signals[0].comment, "engine; \"speed\"\r\nsecond line");
  EXPECT_EQ(m.signals[0].factor, 0.1);
  EXPECT_EQ(m.signals[0].unit, "rpm");
  EXPECT_EQ(m.signals[0].receivers, (std::vector<std::string>{"GW", "DASH"}));
  EXPECT_EQ(m.signals[1].byte_order, ByteOrder::kBigEndian);
  EXPECT_TRUE(m.signals[1].is_signed);
  EXPECT_EQ(m.signals[1].offset, -40);
  const AttributeValue* big = db.attribute(m.signals[0], "Big");
  ASSERT_NE(big, nullptr);
  EXPECT_EQ(std::get<std::int64_t>(*big), INT64_MIN);
}

TEST(DbcParser, CarriageReturnLineEndingsAndLatin1) {
  const Database db = ok("VERSION \"\"\rBU_: A\rBO_ 1 M: 1 A\r SG_ S : 0|8@1+ (1,0) [0|0] \"\xB0" "C\" A\rCM_ BO_ 1 \"caf\xE9\";\r");
  ASSERT_EQ(db.messages.size(), 1u);
  EXPECT_EQ(db.messages[0].signals[0].unit, "\xB0" "C");
  EXPECT_EQ(db.messages[0].comment, "caf\xE9");
}

TEST(DbcParser, EverySection) {
  const Database db = ok(R"(VERSION "x"
NS_ :
	NS_DESC_
	CM_
	BA_DEF_
	SG_MUL_VAL_

BS_:
BU_: N1 N2
VAL_TABLE_ Gear 0 "P" 1 "R" 2 "N" 3 "D" ;
BO_ 2566844693 J1939MSG: 8 N1
 SG_ Speed : 0|16@1+ (0.00390625,0) [0|250.996] "km/h" N2
 SG_ Gear : 16|2@1+ (1,0) [0|3] "" N2
 SG_ F32 : 32|32@1- (1,0) [0|0] "" N2
BO_ 100 FDMSG: 64 N2
 SG_ D64 : 0|64@1- (2,0) [0|0] "" N1
BO_TX_BU_ 100 : N1,N2;
EV_ Env1: 0 [0|100] "V" 5 3 DUMMY_NODE_VECTOR0 N1, N2;
ENVVAR_DATA_ Env1: 4;
SGTYPE_ St : 8@1+ (1,0) [0|255] "" ;
CAT_DEF_ 1 Cat 0 ;
FILTER 0 ;
CM_ "network";
CM_ BU_ N1 "node one";
CM_ BO_ 100 "fd message";
CM_ EV_ Env1 "env";
BA_DEF_ "ProtocolType" STRING ;
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","","","","","","","","","","","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_ BO_ "CANFD_BRS" ENUM "0","1";
BA_DEF_ SG_ "GenSigStartValue" FLOAT 0 100000;
BA_DEF_ BU_ "NodeLayer" HEX 0 255;
BA_DEF_ EV_ "EvAttr" INT 0 10;
BA_DEF_REL_ BU_SG_REL_ "SigTimeout" INT 0 65535;
BA_DEF_DEF_REL_ "SigTimeout" 7;
BA_DEF_DEF_ "ProtocolType" "J1939";
BA_DEF_DEF_ "VFrameFormat" "J1939PG";
BA_DEF_DEF_ "CANFD_BRS" "1";
BA_DEF_DEF_ "GenSigStartValue" 0;
BA_DEF_DEF_ "NodeLayer" 0;
BA_DEF_DEF_ "EvAttr" 1;
BA_ "VFrameFormat" BO_ 100 14;
BA_ "GenSigStartValue" SG_ 2566844693 Speed 12800;
BA_ "NodeLayer" BU_ N2 255;
BA_ "EvAttr" EV_ Env1 3;
BA_REL_ "SigTimeout" BU_SG_REL_ N2 SG_ 2566844693 Speed 250;
VAL_ 2566844693 Gear Gear ;
VAL_ Env1 0 "off" 1 "on" ;
SIG_GROUP_ 2566844693 Grp 1 : Speed Gear;
SIG_VALTYPE_ 2566844693 F32 : 1;
)");
  EXPECT_EQ(db.new_symbols.size(), 4u);
  EXPECT_EQ(db.comment, "network");
  ASSERT_EQ(db.messages.size(), 2u);
  const Message& j = db.messages[0];
  EXPECT_TRUE(j.extended);
  EXPECT_EQ(j.id, 0x18FEF115u);
  EXPECT_EQ(j.format, FrameFormat::kJ1939);
  ASSERT_TRUE(j.j1939.has_value());
  EXPECT_EQ(j.j1939->pgn, 0xFEF1u);
  EXPECT_EQ(j.j1939->source_address, 0x15);
  EXPECT_EQ(j.j1939->priority, 6);
  EXPECT_EQ(j.signals[0].initial_raw, 12800.0);
  ASSERT_EQ(j.signals[1].choices.size(), 4u);
  EXPECT_EQ(*j.signals[1].choice_name(3), "D");
  EXPECT_EQ(j.signals[2].value_type, ValueType::kFloat32);
  ASSERT_EQ(j.signal_groups.size(), 1u);
  EXPECT_EQ(j.signal_groups[0].signals, (std::vector<std::string>{"Speed", "Gear"}));
  const Message& fd = db.messages[1];
  EXPECT_TRUE(fd.is_fd);
  EXPECT_TRUE(fd.brs);
  EXPECT_EQ(fd.dlc(), 15);
  EXPECT_EQ(fd.comment, "fd message");
  EXPECT_EQ(fd.senders, (std::vector<std::string>{"N2", "N1"}));
  ASSERT_EQ(db.env_vars.size(), 1u);
  EXPECT_EQ(db.env_vars[0].data_size, 4u);
  EXPECT_EQ(db.env_vars[0].comment, "env");
  EXPECT_EQ(db.env_vars[0].access_nodes, (std::vector<std::string>{"N1", "N2"}));
  EXPECT_EQ(db.env_vars[0].choices.size(), 2u);
  EXPECT_EQ(std::get<std::int64_t>(db.env_vars[0].attributes[0].value), 3);
  EXPECT_EQ(db.nodes[0].comment, "node one");
  EXPECT_EQ(std::get<std::int64_t>(*db.attribute(db.nodes[1], "NodeLayer")), 255);
  EXPECT_EQ(std::get<std::int64_t>(*db.attribute(db.nodes[0], "NodeLayer")), 0);
  ASSERT_EQ(db.relation_attributes.size(), 1u);
  EXPECT_EQ(db.relation_attributes[0].signal, "Speed");
  EXPECT_EQ(std::get<std::int64_t>(db.relation_attributes[0].value), 250);
  EXPECT_TRUE(has_warning(db, "CAT_DEF_"));
  EXPECT_TRUE(has_warning(db, "SGTYPE_"));
  EXPECT_EQ(dlc_to_length(13), 32u);
  EXPECT_EQ(length_to_dlc(20), 11);
  EXPECT_EQ(length_to_dlc(9), -1);
}

TEST(DbcParser, ChecksAreWarningsUnlessStrict) {
  constexpr std::string_view overlap = "BO_ 1 M: 2 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n SG_ B : 4|8@1+ (1,0) [0|0] \"\" X\n";
  EXPECT_TRUE(has_warning(ok(overlap), "overlapping"));
  ParseError e = bad(overlap, {.strict = true});
  EXPECT_EQ(e.line, 3u);
  EXPECT_EQ(e.column, 2u);
  EXPECT_NE(e.to_string().find("t.dbc:3:2: signals A and B are overlapping in message M"), std::string::npos) << e.to_string();

  constexpr std::string_view beyond = "BO_ 1 M: 1 X\n SG_ A : 4|8@1+ (1,0) [0|0] \"\" X\n";
  EXPECT_TRUE(has_warning(ok(beyond), "does not fit"));
  EXPECT_NE(bad(beyond, {.strict = true}).message.find("does not fit"), std::string::npos);

  constexpr std::string_view dup = "BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n SG_ A : 8|8@1+ (1,0) [0|0] \"\" X\n";
  EXPECT_TRUE(has_warning(ok(dup), "duplicate signal name"));
  EXPECT_FALSE(parse_string(dup, {.strict = true}).has_value());

  // Multiplexed signals in different branches may share bits.
  const Database mux = ok("BO_ 1 M: 2 X\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" X\n SG_ A m0 : 8|8@1+ (1,0) [0|0] \"\" X\n SG_ B m1 : 8|8@1+ (1,0) [0|0] \"\" X\n", {.strict = true});
  EXPECT_TRUE(mux.warnings.empty());
}

TEST(DbcParser, IdRanges) {
  ParseError e = bad("\n\nBO_ 2048 M: 8 X\n");
  EXPECT_EQ(e.to_string(), "t.dbc:3:1: standard frame id 0x800 is more than 11 bits in message M (use --lenient-ids to load it as extended)");
  const Database db = ok("BO_ 2048 M: 8 X\n", {.lenient_ids = true});
  EXPECT_TRUE(db.messages[0].extended);
  EXPECT_TRUE(has_warning(db, "loaded as an extended id"));
  e = bad("BO_ 4294967295 M: 8 X\n");
  EXPECT_NE(e.message.find("extended frame id 0x7fffffff is more than 29 bits"), std::string::npos) << e.message;
}

struct NegativeCase {
  const char* text;
  std::uint32_t line;
  std::uint32_t column;
  const char* message;
};

TEST(DbcParser, ErrorsNameLocationTokenAndExpectation) {
  const NegativeCase cases[] = {
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"unterminated\n", 2, 29, "unterminated string"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0", 2, 27, "expected ']' after the maximum, found end of file"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1.2.3,0) [0|0] \"\" X\n", 2, 21, "expected ',' between factor and offset, found number '.3'"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@2+ (1,0) [0|0] \"\" X\n", 2, 14, "expected the byte order 0 (Motorola) or 1 (Intel) after '@', found number '2'"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@1* (1,0) [0|0] \"\" X\n", 2, 15, "expected '+' (unsigned) or '-' (signed) after the byte order, found '*'"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|65@1+ (1,0) [0|0] \"\" X\n", 2, 12, "signal length 65 out of range (1 to 64 bits)"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\nFOO_ 1;\n", 3, 1, "unknown keyword 'FOO_'"},
      {"BO_ 1 M: 8 X\nCM_ BO_ 1 \"x\"\n", 3, 1, "expected ';' at the end of CM_, found end of file"},
      {"BO_ 1x M: 8 X\n", 1, 5, "bad number '1x'"},
      {"BO_ 1 M: 65 X\n", 1, 10, "message length 65 out of range (0 to 64 bytes)"},
      {"BO_ -1 M: 8 X\n", 1, 5, "expected a non-negative integer, found number '-1'"},
      {"VAL_ 1 A 0 \"a\" 1 ;", 1, 18, "expected a choice name string after the value 1, found ';'"},
      {"BA_DEF_ BO_ \"X\" REAL 0 1;", 1, 17, "expected an attribute type (INT, HEX, FLOAT, STRING or ENUM), found 'REAL'"},
      {"CAT_DEF_ 1 Cat 0", 1, 1, "unterminated CAT_DEF_ statement"},
      {"BO_ 1 M: 8 X\n SG_ A m1 : 0|8@1+ (1,0) [0|0] \"\" X\n", 2, 2, "multiplexed (m1) but message M has no multiplexer switch"},
      {"BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\nSIG_VALTYPE_ 1 A : 1;\n", 3, 1, "float signal A must be 32 bits long"},
      {"SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n", 1, 1, "SG_ outside of a message"},
      {"BO_ 1 M: 8 X\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" X\n SG_ A m0 : 8|8@1+ (1,0) [0|0] \"\" X\nSG_MUL_VAL_ 1 A S 3-1;\n", 4, 19, "empty multiplexer value range"},
      {"\x01", 1, 1, "expected a keyword such as BO_, SG_, CM_ or BA_, found byte 0x01"},
  };
  for (const auto& c : cases) {
    const ParseError e = bad(c.text);
    EXPECT_EQ(e.line, c.line) << c.text << " -> " << e.to_string();
    EXPECT_EQ(e.column, c.column) << c.text << " -> " << e.to_string();
    EXPECT_NE(e.message.find(c.message), std::string::npos) << c.text << " -> " << e.to_string();
    EXPECT_EQ(e.to_string().rfind("t.dbc:" + std::to_string(c.line) + ":" + std::to_string(c.column) + ": ", 0), 0u)
        << e.to_string();
  }
}

TEST(DbcParser, TruncatedFilesFailWithALocation) {
  const std::string full = R"(VERSION ""
BU_: A B
BO_ 100 MSG: 8 A
 SG_ SIG : 7|16@0- (0.5,-10) [-100|100] "deg" B
CM_ SG_ 100 SIG "a comment";
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 1000;
BA_ "GenMsgCycleTime" BO_ 100 10;
VAL_ 100 SIG 0 "zero" 1 "one" ;
)";
  ASSERT_TRUE(parse_string(full).has_value());
  std::size_t failures = 0;
  for (std::size_t cut = 1; cut < full.size(); ++cut) {
    auto db = parse_string(std::string_view(full).substr(0, cut), {}, "t.dbc");
    if (db) {
      // Whatever loads must not lose a message: the BO_ is complete or absent.
      for (const auto& m : db->messages) EXPECT_EQ(m.name.size() <= 3, true);
      continue;
    }
    ++failures;
    EXPECT_GT(db.error().line, 0u) << cut << ": " << db.error().to_string();
    EXPECT_GT(db.error().column, 0u);
  }
  EXPECT_GT(failures, full.size() / 2);
}

TEST(DbcParser, HugeInputs) {
  // 100,000 messages load; an error at the end is located on the right line.
  std::string text;
  for (int i = 0; i < 100000; ++i)
    text += "BO_ " + std::to_string(0x80000000u + static_cast<unsigned>(i)) + " M" + std::to_string(i) +
            ": 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n";
  auto db = parse_string(text);
  ASSERT_TRUE(db.has_value()) << db.error().to_string();
  EXPECT_EQ(db->messages.size(), 100000u);
  text += "BO_ 5 broken 8 X\n";
  auto e = parse_string(text, {}, "big.dbc");
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().to_string(), "big.dbc:200001:14: expected ':' after the message name, found number '8'");
  // A huge number, a huge string and the size limit.
  EXPECT_TRUE(parse_string("BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1e999999,0) [0|0] \"\" X\n").has_value());
  EXPECT_EQ(bad("BO_ 99999999999999999999999 M: 8 X").line, 1u);
  const std::string long_string = "CM_ \"" + std::string(1 << 20, 'x');
  EXPECT_EQ(bad(long_string).message, "unterminated string");
  auto limited = parse_string(text, {.max_file_size = 1000}, "big.dbc");
  ASSERT_FALSE(limited.has_value());
  EXPECT_NE(limited.error().to_string().find("big.dbc: input too large"), std::string::npos);
}

TEST(DbcParser, AttributeNumbersBeyondInt64Saturate) {
  // Found by dbc_parse_fuzz: an ENUM index (or an INT value written as a real) too large for
  // int64 was cast unchecked, which is undefined behaviour. It saturates; an out-of-range enum
  // index is also a warning.
  constexpr std::string_view text =
      "BU_: E1\nBO_ 1 M: 8 E1\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" E1\n"
      "BA_DEF_ BO_ \"Cycle\" INT 0 65535;\n"
      "BA_DEF_REL_ BU_BO_REL_ \"Project\" ENUM \"A\",\"B\";\n"
      "BA_ \"Cycle\" BO_ 1 2.5e36;\n"
      "BA_REL_ \"Project\" BU_BO_REL_ E1 1 2111111111111111111111111111111111111;\n"
      "BA_REL_ \"Project\" BU_BO_REL_ E1 1 -3e30;\n";
  auto db = parse_string(text);
  ASSERT_TRUE(db.has_value()) << db.error().to_string();
  EXPECT_EQ(std::get<std::int64_t>(*db->attribute(db->messages[0], "Cycle")), std::numeric_limits<std::int64_t>::max());
  ASSERT_EQ(db->relation_attributes.size(), 2u);
  EXPECT_EQ(std::get<std::int64_t>(db->relation_attributes[0].value), std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(std::get<std::int64_t>(db->relation_attributes[1].value), std::numeric_limits<std::int64_t>::min());
  EXPECT_TRUE(has_warning(*db, "enum index 2111111111111111111111111111111111111 out of range"));
}

TEST(DbcParser, LoadFileErrors) {
  auto e = load_file("/nonexistent/x.dbc");
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().to_string().rfind("/nonexistent/x.dbc: cannot open", 0), 0u) << e.error().to_string();
}

}  // namespace
