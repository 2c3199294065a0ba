// The `anglegw dbc` subcommands, run as a process.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>
#include <sys/wait.h>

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
