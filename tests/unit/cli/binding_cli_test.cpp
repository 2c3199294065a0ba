// One signal binding serves every command: an EOL bench whose sensor ECU and reference encoder
// speak another layout (other ids, other DataIDs, signals elsewhere) is calibrated, reported,
// simulated and run through the same `--config` tables, with the same results as the same samples
// in the shipped layout.
//
// The other layout is made here by hand, not by the binding under test: every frame of a
// shipped-layout log is unpacked from its bytes and packed again into the OEM layout with this
// file's own CRC-8H2F.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "test_files.hpp"

namespace anglegw::test {
namespace {

// The OEM bench layout, appended to the shipped anglegw.dbc (whose outputs the gateway keeps).
constexpr const char* kOemMessages = R"(
BO_ 801 HALL_RAW: 8 SENSOR_ECU
 SG_ HX : 0|16@1- (1,0) [-32768|32767] "counts" GATEWAY
 SG_ HY : 16|16@1- (1,0) [-32768|32767] "counts" GATEWAY
 SG_ HT : 32|16@1- (0.01,0) [-327.68|327.67] "degC" GATEWAY
 SG_ HS : 48|4@1+ (1,0) [0|15] "" GATEWAY
 SG_ ALIVE : 52|4@1+ (1,0) [0|15] "" GATEWAY
 SG_ CHK : 56|8@1+ (1,0) [0|255] "" GATEWAY

BO_ 802 BENCH_REF: 8 REFERENCE
 SG_ CHK : 0|8@1+ (1,0) [0|255] "" GATEWAY
 SG_ POS : 8|32@1+ (0.00001,0) [0|359.99999] "deg" GATEWAY
 SG_ AT_POS : 40|1@1+ (1,0) [0|1] "" GATEWAY
 SG_ ALIVE : 44|4@1+ (1,0) [0|15] "" GATEWAY
)";
constexpr std::uint8_t kHallDataId = 0x5A;
constexpr std::uint8_t kRefDataId = 0x5B;

std::string oem_dbc_text() {
  std::string text = read_text(source_dir() / "dbc/anglegw.dbc");
  // New messages go before the first comment; their DataIDs after the last attribute.
  text.insert(text.find("\nCM_ "), kOemMessages);
  text += "BA_ \"DataID\" BO_ 801 " + std::to_string(kHallDataId) + ";\n";
  text += "BA_ \"DataID\" BO_ 802 " + std::to_string(kRefDataId) + ";\n";
  return text;
}

std::string oem_config_text(const std::filesystem::path& dbc) {
  return "[gateway]\ndbc = \"" + dbc.string() + R"("

[[sensor]]
number = 1

[sensor.roles]
raw_x = "HALL_RAW.HX"
raw_y = "HALL_RAW.HY"
temperature = "HALL_RAW.HT"
sensor_status = "HALL_RAW.HS"
sensor_raw_counter = "HALL_RAW.ALIVE"
sensor_raw_checksum = "HALL_RAW.CHK"
reference_angle = "BENCH_REF.POS"
reference_in_position = "BENCH_REF.AT_POS"
reference_counter = "BENCH_REF.ALIVE"
reference_checksum = "BENCH_REF.CHK"

[sensor.e2e]
sensor_raw = "crc8h2f"
reference = "crc8h2f"
)";
}

// CRC-8H2F (AUTOSAR: poly 0x2F, init 0xFF, final XOR 0xFF) over the bytes, then the data id.
std::uint8_t crc8h2f(const std::vector<std::uint8_t>& bytes, std::uint8_t data_id) {
  std::uint8_t crc = 0xFF;
  auto feed = [&](std::uint8_t byte) {
    crc ^= byte;
    for (int bit = 0; bit < 8; ++bit) crc = static_cast<std::uint8_t>((crc & 0x80) ? (crc << 1) ^ 0x2F : crc << 1);
  };
  for (std::uint8_t byte : bytes) feed(byte);
  feed(data_id);
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

std::vector<std::uint8_t> hex_bytes(const std::string& hex) {
  std::vector<std::uint8_t> bytes;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) bytes.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  return bytes;
}

std::string to_hex(const std::vector<std::uint8_t>& bytes) {
  std::string hex;
  char digits[3];
  for (std::uint8_t byte : bytes) {
    std::snprintf(digits, sizeof digits, "%02X", byte);
    hex += digits;
  }
  return hex;
}

// SENSOR_RAW (0x0A0: CRC b0, COUNTER b1 low, SENSOR_STATUS b1 high, X b2-3, Y b4-5, T b6-7, all
// little-endian) into HALL_RAW (X b0-1, Y b2-3, T b4-5, status b6 low, counter b6 high, CRC b7).
std::vector<std::uint8_t> hall_raw_of(const std::vector<std::uint8_t>& in) {
  std::vector<std::uint8_t> out(8, 0);
  for (int k = 0; k < 6; ++k) out[static_cast<std::size_t>(k)] = in[static_cast<std::size_t>(k + 2)];
  out[6] = static_cast<std::uint8_t>((in[1] >> 4) | ((in[1] & 0x0F) << 4));
  out[7] = crc8h2f({out.begin(), out.begin() + 7}, kHallDataId);
  return out;
}

// REF_ANGLE (0x0C0: CRC b0, COUNTER b1 low, REF_IN_POSITION b1 bit 4, REF_ANGLE b2-5) into
// BENCH_REF (CRC b0, POS b1-4, AT_POS b5 bit 0, counter b5 high).
std::vector<std::uint8_t> bench_ref_of(const std::vector<std::uint8_t>& in) {
  std::vector<std::uint8_t> out(8, 0);
  for (int k = 0; k < 4; ++k) out[static_cast<std::size_t>(k + 1)] = in[static_cast<std::size_t>(k + 2)];
  out[5] = static_cast<std::uint8_t>(((in[1] >> 4) & 0x01) | ((in[1] & 0x0F) << 4));
  out[0] = crc8h2f({out.begin() + 1, out.end()}, kRefDataId);
  return out;
}

// Every line "(ts) iface ID#DATA" of a shipped-layout log, with the bench frames re-packed.
std::string to_oem_layout(const std::string& log) {
  std::istringstream in(log);
  std::string line, out;
  while (std::getline(in, line)) {
    const auto hash = line.find('#');
    const auto space = line.rfind(' ', hash);
    const std::string id = line.substr(space + 1, hash - space - 1);
    const auto bytes = hex_bytes(line.substr(hash + 1));
    std::string translated = line;
    if (id == "0A0") translated = line.substr(0, space + 1) + "321#" + to_hex(hall_raw_of(bytes));
    if (id == "0C0") translated = line.substr(0, space + 1) + "322#" + to_hex(bench_ref_of(bytes));
    out += translated + "\n";
  }
  return out;
}

class OemBench : public ::testing::Test {
 protected:
  void SetUp() override {
    write_text(dir_ / "oem.dbc", oem_dbc_text());
    write_text(dir_ / "oem.toml", oem_config_text(dir_ / "oem.dbc"));
    ASSERT_EQ(run_cli("simulate " + kBench + " --output " + path("shipped.log") + " > /dev/null"), 0);
    write_text(dir_ / "oem.log", to_oem_layout(read_text(dir_ / "shipped.log")));
  }
  [[nodiscard]] std::string path(const std::string& name) const { return (dir_ / name).string(); }
  [[nodiscard]] std::string config() const { return " --config " + path("oem.toml"); }

  // A stepping bench of 24 positions with a magnet-loss fault, so rejections are compared too.
  const std::string kBench = "--bench stepping --positions 24 --duration 6.2 --noise 3 --fault magnet_loss@2:5";
  TempDir dir_;
};

TEST_F(OemBench, CalibrateWithTheConfigGivesTheShippedLayoutsParameters) {
  for (const char* method : {"nllsq", "dft", "ellipse"}) {
    std::string shipped, oem;
    ASSERT_EQ(run_cli(std::string("calibrate --json --method ") + method + " --log " + path("shipped.log"), &shipped), 0);
    ASSERT_EQ(run_cli(std::string("calibrate --json --method ") + method + config() + " --log " + path("oem.log"), &oem),
              0);
    const auto a = nlohmann::json::parse(shipped);
    const auto b = nlohmann::json::parse(oem);
    EXPECT_GT(a.at("paired").get<int>(), 4000) << method;
    EXPECT_GT(a.at("rejected_status").get<int>(), 0) << method;
    EXPECT_EQ(a, b) << method << "\nshipped: " << shipped << "\noem:     " << oem;
  }
  // Without the config the OEM log holds no frame the shipped layout knows.
  std::string unbound;
  EXPECT_EQ(run_cli("calibrate --json --log " + path("oem.log") + " 2> /dev/null", &unbound), 1);
}

TEST_F(OemBench, ReportWithTheConfigShowsTheSameCalibration) {
  ASSERT_EQ(run_cli("report --log " + path("shipped.log") + " --output " + path("shipped.html") + " > /dev/null"), 0);
  ASSERT_EQ(run_cli("report" + config() + " --log " + path("oem.log") + " --output " + path("oem.html") + " > /dev/null"), 0);
  std::string shipped = read_text(dir_ / "shipped.html");
  std::string oem = read_text(dir_ / "oem.html");
  for (auto* page : {&shipped, &oem}) {  // the pages name their log
    for (const char* name : {"shipped.log", "oem.log"}) {
      for (auto at = page->find(name); at != std::string::npos; at = page->find(name)) page->replace(at, std::string(name).size(), "LOG");
    }
  }
  EXPECT_GT(shipped.size(), 10000u);
  EXPECT_EQ(shipped, oem);
}

TEST_F(OemBench, SimulateWithTheGatewayConfigWritesTheConfiguredLayout) {
  ASSERT_EQ(run_cli("simulate " + kBench + " --gateway-config " + path("oem.toml") + " --output " + path("sim.log") +
                    " > /dev/null"),
            0);
  const std::string simulated = read_text(dir_ / "sim.log");
  EXPECT_GT(simulated.size(), 100000u);
  EXPECT_EQ(simulated, read_text(dir_ / "oem.log"));
}

TEST_F(OemBench, RunWithTheConfigPublishesWhatTheShippedLayoutGives) {
  const std::string common = " --no-persist --calib " + path("none.json");
  ASSERT_EQ(run_cli("run --replay " + path("shipped.log") + " --output " + path("a.log") + common + " 2> /dev/null"), 0);
  ASSERT_EQ(run_cli("run" + config() + " --replay " + path("oem.log") + " --output " + path("b.log") + common + " 2> /dev/null"),
            0);
  const std::string a = read_text(dir_ / "a.log");
  EXPECT_GT(a.size(), 100000u);
  EXPECT_EQ(a, read_text(dir_ / "b.log"));
}

}  // namespace
}  // namespace anglegw::test
