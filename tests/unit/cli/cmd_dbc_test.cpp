// The `anglegw dbc` subcommands, run as a process.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <span>
#include <string>
#include <vector>
#include <sys/wait.h>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/export.hpp"
#include "anglegw/dbc/parser.hpp"
#include "test_files.hpp"

namespace {

struct Output {
  std::string out;
  int code = -1;
};

// The command with its standard error folded into the output.
Output run(const std::string& args) {
  Output o;
  o.code = anglegw::test::run_cli(args + " 2>&1", &o.out);
  return o;
}

anglegw::test::TempDir& scratch() {
  static anglegw::test::TempDir dir;
  return dir;
}

std::filesystem::path write_temp(const std::string& name, const std::string& text) {
  const auto path = scratch() / name;
  anglegw::test::write_text(path, text);
  return path;
}

constexpr const char* kDbc = R"(VERSION ""
BU_: EPS GW
BO_ 37 STEER: 8 EPS
 SG_ ANGLE : 7|16@0- (0.1,0) [-3276.8|3276.7] "deg" GW
 SG_ STATUS : 27|4@0+ (1,0) [0|15] "" GW
 SG_ COUNTER : 44|4@1+ (1,0) [0|15] "" GW
BO_ 2147483748 FDMSG: 12 GW
 SG_ BIG : 0|64@1+ (1,0) [0|0] "" EPS
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","","","","","","","","","","","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 2147483748 15;
CM_ SG_ 37 ANGLE "steering | angle";
VAL_ 37 STATUS 0 "OK" 15 "FAULT";
)";

TEST(DbcCli, CheckDumpDecodeEncodeDoc) {
  const auto dbc = write_temp("a.dbc", kDbc);
  Output o = run("dbc check " + dbc.string());
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("2 messages, 4 signals, 0 warnings"), std::string::npos) << o.out;

  o = run("dbc dump " + dbc.string());
  ASSERT_EQ(o.code, 0) << o.out;
  const auto j = nlohmann::json::parse(o.out);
  EXPECT_EQ(j["messages"][1]["is_fd"], true);
  EXPECT_EQ(j["messages"][1]["extended"], true);
  EXPECT_EQ(j["messages"][0]["signals"][1]["choices"]["15"], "FAULT");

  o = run("dbc encode " + dbc.string() + " STEER ANGLE=-12.3 STATUS=FAULT COUNTER=5");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(o.out, "025#FF85000F00500000\n");
  o = run("dbc encode " + dbc.string() + " FDMSG BIG=18446744073709551615");
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(o.out, "00000064##0FFFFFFFFFFFFFFFF00000000\n");
  o = run("dbc encode " + dbc.string() + " STEER ANGLE=-12.3 STATUS=16 COUNTER=5");
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find("anglegw: dbc encode: STATUS: value out of range"), std::string::npos) << o.out;
  EXPECT_EQ(run("dbc encode " + dbc.string() + " STEER ANGLE=-12.3 STATUS=16 COUNTER=5 --range clamp").out,
            "025#FF85000F00500000\n");
  EXPECT_EQ(run("dbc encode " + dbc.string() + " STEER ANGLE=1").code, 1);  // missing signals
  EXPECT_EQ(run("dbc encode " + dbc.string() + " STEER ANGLE=1 --fill").out, "025#000A000000000000\n");

  const auto log = write_temp("a.log",
                              "(1436509052.249713) vcan0 025#FF85000F00500000\n"
                              "(1436509052.250000) vcan0 123#00\n"
                              "(1436509052.250100) vcan1 00000064##5FFFFFFFFFFFFFFFF00000000\n");
  o = run("dbc decode " + dbc.string() + " " + log.string());
  EXPECT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(o.out,
            "{\"timestamp\": 1436509052.249713, \"interface\": \"vcan0\", \"id\": 37, \"extended\": false, \"message\": "
            "\"STEER\", \"signals\": {\"ANGLE\": -12.3, \"STATUS\": 15, \"COUNTER\": 5}, \"choices\": {\"STATUS\": "
            "\"FAULT\"}}\n"
            "{\"timestamp\": 1436509052.2501, \"interface\": \"vcan1\", \"id\": 100, \"extended\": true, \"message\": "
            "\"FDMSG\", \"signals\": {\"BIG\": 18446744073709551615}, \"choices\": {}}\n");
  o = run("dbc decode --unknown " + dbc.string() + " < " + log.string());
  EXPECT_NE(o.out.find("\"id\": 291, \"extended\": false, \"unknown\": true, \"data\": \"00\""), std::string::npos) << o.out;

  o = run("dbc doc " + dbc.string());
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("## STEER (0x25)"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("| ANGLE | 7\\|16 | Motorola | signed | 0.1 | 0 | [-3276.8, 3276.7] | deg |  | steering \\| angle |"),
            std::string::npos)
      << o.out;
  EXPECT_NE(o.out.find("0 = OK<br>15 = FAULT"), std::string::npos);

  const auto bad = write_temp("bad.dbc", "BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"x\n");
  o = run("dbc check " + bad.string());
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.out.find(bad.string() + ":2:29: unterminated string"), std::string::npos) << o.out;
  EXPECT_EQ(run("dbc check /nonexistent.dbc").code, 3);
  for (const auto& p : {dbc, log, bad}) std::filesystem::remove(p);
}

}  // namespace

// ---- decode: the JSON lines of the first release, byte for byte, and CSV ----------------------

namespace decode_formats {

using namespace anglegw;

// Multiplexed, signed, scaled, float, 64-bit, choices, extended, FD, a name two messages share.
constexpr const char* kDecodeDbc = R"(VERSION ""
BU_: A B
BO_ 100 MUXED: 8 A
 SG_ MUX M : 0|4@1+ (1,0) [0|15] "" B
 SG_ SIG_A m0 : 8|16@1- (0.01,-5) [-330|330] "V" B
 SG_ SIG_B m1 : 15|12@0+ (2,100) [0|8290] "" B
 SG_ COMMON : 32|8@1+ (1,0) [0|255] "" B
BO_ 2147484000 EXT_FLOAT: 8 A
 SG_ F32 : 0|32@1- (1,0) [0|0] "" B
 SG_ MODE : 32|3@1+ (1,0) [0|7] "" B
 SG_ F64S : 40|24@1- (0.125,0.5) [0|0] "" B
BO_ 300 FDM: 16 A
 SG_ BIG : 0|64@1+ (1,0) [0|0] "" B
 SG_ NEG : 64|16@1- (0.5,0) [0|0] "" B
 SG_ COMMON : 80|8@1+ (1,0) [0|255] "" B
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","","","","","","","","","","","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 300 14;
SIG_VALTYPE_ 2147484000 F32 : 1;
VAL_ 2147484000 MODE 0 "OFF" 1 "ON" 7 "ERR \"quoted\"";
VAL_ 100 MUX 0 "A" 1 "B";
)";

struct Line {
  std::string candump;   // the log line
  std::string expected;  // what the first release printed for it (empty: nothing)
};

std::string hex_upper(const std::uint8_t* data, std::size_t n) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += {kHex[data[i] >> 4], kHex[data[i] & 0xF]};
  return s;
}

// The first release's formatter (cli/src/cmd_dbc.cpp before the rewrite), kept as the oracle.
std::string old_timestamp(std::int64_t ns) {
  const std::uint64_t a = static_cast<std::uint64_t>(ns);
  char frac[16];
  std::snprintf(frac, sizeof frac, "%09llu", static_cast<unsigned long long>(a % 1000000000u));
  std::string f = frac;
  while (f.size() > 1 && f.back() == '0') f.pop_back();
  return std::to_string(a / 1000000000u) + "." + f;
}

std::string old_line(const dbc::Codec& codec, std::int64_t ns, const std::string& iface, std::uint32_t id, bool extended,
                     const std::uint8_t* data, std::size_t length, bool unknown) {
  std::string line = "{\"timestamp\": " + old_timestamp(ns) + ", \"interface\": " + dbc::json_string(iface) +
                     ", \"id\": " + std::to_string(id) + (extended ? ", \"extended\": true" : ", \"extended\": false");
  const dbc::MessageCodec* mc = codec.find(id, extended);
  if (!mc) {
    if (!unknown) return "";
    std::string hex;
    static constexpr char kHex[] = "0123456789abcdef";
    for (std::size_t i = 0; i < length; ++i) hex += {kHex[data[i] >> 4], kHex[data[i] & 0xF]};
    return line + ", \"unknown\": true, \"data\": \"" + hex + "\"}\n";
  }
  const dbc::Message& m = mc->message();
  std::vector<dbc::DecodedSignal> out(mc->signal_count());
  const dbc::DecodeResult r = mc->decode(std::span<const std::uint8_t>(data, length), out);
  line += ", \"message\": " + dbc::json_string(m.name) + ", \"signals\": {";
  std::string choices;
  bool first = true;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!out[i].present) continue;
    const dbc::Signal& s = m.signals[i];
    if (!first) line += ", ";
    first = false;
    line += dbc::json_string(s.name) + ": " + dbc::json_number(out[i].physical);
    if (!s.choices.empty() && out[i].raw.kind != dbc::Value::Kind::kDouble) {
      if (const std::string* name = s.choice_name(out[i].raw.i)) {
        if (!choices.empty()) choices += ", ";
        choices += dbc::json_string(s.name) + ": " + dbc::json_string(*name);
      }
    }
  }
  line += "}, \"choices\": {" + choices + "}";
  if (r.flags & dbc::kDecodeShortFrame) line += ", \"short_frame\": true";
  if (r.flags & dbc::kDecodeUnknownMultiplexer) line += ", \"unknown_multiplexer\": true";
  return line + "}\n";
}

std::vector<Line> random_lines(const dbc::Codec& codec, std::uint64_t seed, std::size_t count) {
  std::printf("decode log: seed %llu, %zu lines\n", static_cast<unsigned long long>(seed), count);
  std::mt19937_64 rng(seed);
  std::vector<Line> lines;
  std::int64_t ns = 1'436'509'052'000'000'000;
  for (std::size_t i = 0; i < count; ++i) {
    ns += static_cast<std::int64_t>(rng() % 3000) * 1000;  // some stamps equal, some whole seconds
    const unsigned pick = static_cast<unsigned>(rng() % 6);
    std::uint32_t id = 100;
    bool extended = false, fd = false;
    if (pick == 1) id = 352, extended = true;
    if (pick == 2) id = 300, fd = true;
    if (pick == 3) id = static_cast<std::uint32_t>(rng() % 0x7FF);
    std::uint8_t data[64];
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    if (pick == 0 && (rng() & 1) != 0) data[0] = static_cast<std::uint8_t>((data[0] & 0xF0) | (rng() % 3));
    if (pick == 1 && (rng() & 3) == 0) std::memcpy(data, "\x00\x00\xc0\x7f", 4);  // NaN
    if (pick == 1 && (rng() & 7) == 0) std::memcpy(data, "\x00\x00\x80\xff", 4);  // -inf
    std::size_t length = fd ? (rng() % 3 == 0 ? 12 : 16) : 8;
    if ((rng() % 5) == 0) length = rng() % length;  // short frames
    char stamp[40];
    std::snprintf(stamp, sizeof stamp, "(%lld.%06lld) ", static_cast<long long>(ns / 1'000'000'000),
                  static_cast<long long>(ns % 1'000'000'000 / 1000));
    char id_text[16];
    std::snprintf(id_text, sizeof id_text, extended ? "%08X" : "%03X", id);
    const std::string iface = pick == 4 ? "can\"x" : "vcan0";
    Line line;
    if (pick == 5) {  // remote and error frames are never decoded
      line.candump = std::string(stamp) + iface + " " + id_text + "#R2";
    } else {
      line.candump = std::string(stamp) + iface + " " + id_text + (fd ? "##1" : "#") + hex_upper(data, length);
      line.expected = old_line(codec, ns, iface, id, extended, data, length, true);
    }
    lines.push_back(line);
  }
  return lines;
}

TEST(DbcCliDecode, JsonLinesAreTheFirstReleasesByteForByte) {
  const auto dbc_path = write_temp("decode.dbc", kDecodeDbc);
  auto db = dbc::load_file(dbc_path.string(), {});
  ASSERT_TRUE(db) << db.error().to_string();
  const dbc::Codec codec(*db);
  const auto lines = random_lines(codec, 20261220, 20000);
  std::string log, expected;
  for (const auto& l : lines) {
    log += l.candump + "\n";
    expected += l.expected;
  }
  const auto log_path = write_temp("decode.log", log);
  Output o;
  o.code = anglegw::test::run_cli("dbc decode --unknown " + dbc_path.string() + " " + log_path.string(), &o.out);
  ASSERT_EQ(o.code, 0);
  EXPECT_TRUE(o.out == expected) << "first difference at byte "
                                 << std::mismatch(o.out.begin(), o.out.end(), expected.begin(), expected.end()).first - o.out.begin();
  EXPECT_NE(expected.find("\"NaN\""), std::string::npos) << "the log exercises NaN";
  EXPECT_NE(expected.find("short_frame"), std::string::npos);
  EXPECT_NE(expected.find("unknown_multiplexer"), std::string::npos);
}

std::vector<std::string> split(const std::string& row) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (std::size_t i = 0; i < row.size(); ++i) {
    const char c = row[i];
    if (quoted) {
      if (c == '"' && i + 1 < row.size() && row[i + 1] == '"') cell += '"', ++i;
      else if (c == '"') quoted = false;
      else cell += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  cells.push_back(cell);
  return cells;
}

TEST(DbcCliDecode, CsvHasARowPerFrameAndAColumnPerSignal) {
  const auto dbc_path = write_temp("csv.dbc", kDecodeDbc);
  auto db = dbc::load_file(dbc_path.string(), {});
  ASSERT_TRUE(db);
  const dbc::Codec codec(*db);
  const auto lines = random_lines(codec, 20261221, 3000);
  std::string log;
  for (const auto& l : lines) log += l.candump + "\n";
  const auto log_path = write_temp("csv.log", log);
  Output json, csv;
  json.code = anglegw::test::run_cli("dbc decode " + dbc_path.string() + " " + log_path.string(), &json.out);
  csv.code = anglegw::test::run_cli("dbc decode --format csv " + dbc_path.string() + " " + log_path.string(), &csv.out);
  ASSERT_EQ(json.code, 0);
  ASSERT_EQ(csv.code, 0);
  std::vector<std::string> rows;
  for (std::size_t pos = 0, end; (end = csv.out.find('\n', pos)) != std::string::npos; pos = end + 1)
    rows.push_back(csv.out.substr(pos, end - pos));
  ASSERT_FALSE(rows.empty());
  const auto header = split(rows[0]);
  EXPECT_EQ(header, (std::vector<std::string>{"timestamp", "interface", "id", "message", "MUX", "SIG_A", "SIG_B",
                                               "MUXED.COMMON", "F32", "MODE", "F64S", "BIG", "NEG", "FDM.COMMON"}));
  // Every JSON object is one row with the same numbers.
  std::vector<nlohmann::json> objects;
  for (std::size_t pos = 0, end; (end = json.out.find('\n', pos)) != std::string::npos; pos = end + 1)
    objects.push_back(nlohmann::json::parse(json.out.substr(pos, end - pos)));
  ASSERT_EQ(rows.size(), objects.size() + 1);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const auto cells = split(rows[i + 1]);
    ASSERT_EQ(cells.size(), header.size()) << rows[i + 1];
    const auto& o = objects[i];
    EXPECT_EQ(cells[1], o["interface"].get<std::string>());
    EXPECT_EQ(cells[2], std::to_string(o["id"].get<std::uint32_t>()));
    EXPECT_EQ(cells[3], o["message"].get<std::string>());
    EXPECT_EQ(std::stod(cells[0]), o["timestamp"].get<double>());
    for (std::size_t c = 4; c < header.size(); ++c) {
      const std::string& name = header[c];
      const std::string key = name.find('.') != std::string::npos ? name.substr(name.find('.') + 1) : name;
      const bool mine = name.find('.') == std::string::npos || name.rfind(o["message"].get<std::string>() + ".", 0) == 0;
      const auto& signals = o["signals"];
      if (!mine || !signals.contains(key)) {
        EXPECT_EQ(cells[c], "") << name << " in row " << i + 1;
        continue;
      }
      const auto& v = signals[key];
      if (v.is_string()) {
        EXPECT_EQ(cells[c], v == "NaN" ? "NaN" : v == "Infinity" ? "inf" : "-inf") << name;
      } else if (v.is_number_unsigned()) {
        EXPECT_EQ(cells[c], std::to_string(v.get<std::uint64_t>())) << name;
      } else if (v.is_number_integer()) {
        EXPECT_EQ(cells[c], std::to_string(v.get<std::int64_t>())) << name;
      } else {
        EXPECT_EQ(std::stod(cells[c]), v.get<double>()) << name;
      }
    }
  }
  // --message: those messages' rows and columns only.
  Output some;
  some.code = anglegw::test::run_cli("dbc decode --format csv --message FDM --message 100 " + dbc_path.string() + " " +
                                         log_path.string(),
                                     &some.out);
  ASSERT_EQ(some.code, 0);
  EXPECT_EQ(some.out.substr(0, some.out.find('\n')), "timestamp,interface,id,message,BIG,NEG,FDM.COMMON,MUX,SIG_A,SIG_B,MUXED.COMMON");
  EXPECT_EQ(some.out.find(",EXT_FLOAT,"), std::string::npos);
  EXPECT_EQ(run("dbc decode --format csv --message NOPE " + dbc_path.string() + " " + log_path.string()).code, 2);
  EXPECT_EQ(run("dbc decode --format csv --unknown " + dbc_path.string() + " " + log_path.string()).code, 2);
}

}  // namespace decode_formats
