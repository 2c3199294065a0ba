// vcan: `anglegw simulate --iface vcan0` → `candump -L vcan0` (can-utils) → our decoder → equal to --truth.
// Runs natively with a vcan0, or inside User-Mode Linux (vcan-scripts/uml-run.sh). Without vcan0 it fails.
// Traffic stays at or below 200 frames/s (UML has one slow CPU).

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/candump.hpp"
#include "test_paths.hpp"

namespace {

namespace fs = std::filesystem;

constexpr const char* kIface = "vcan0";

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           (std::string("anglegw-simvcan-") + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// `candump -L IFACE` with stdout to a file, stopped with SIGINT.
class Candump {
 public:
  Candump(const std::string& iface, const fs::path& out) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0) ::_exit(126);
      ::dup2(fd, 1);
      ::close(fd);
      ::execlp("candump", "candump", "-L", iface.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~Candump() { stop(); }
  Candump(const Candump&) = delete;
  Candump& operator=(const Candump&) = delete;
  [[nodiscard]] bool started() const { return pid_ > 0; }
  // Exit status after SIGINT (candump exits 0), or -1.
  int stop() {
    if (pid_ <= 0) return -1;
    ::kill(pid_, SIGINT);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  // Still running (not exited early, e.g. because the interface is missing).
  bool running() {
    int status = 0;
    return pid_ > 0 && ::waitpid(pid_, &status, WNOHANG) == 0;
  }

 private:
  pid_t pid_ = -1;
};

std::uint8_t crc8h2f_bitwise(const std::vector<std::uint8_t>& bytes) {
  unsigned crc = 0xFF;
  for (std::uint8_t b : bytes) {
    crc ^= b;
    for (int i = 0; i < 8; ++i) crc = (crc & 0x80u) != 0 ? ((crc << 1) ^ 0x2Fu) & 0xFFu : (crc << 1) & 0xFFu;
  }
  return static_cast<std::uint8_t>(crc ^ 0xFFu);
}

bool e2e_ok(const anglegw::protocol::Frame& f, std::uint8_t data_id) {
  std::vector<std::uint8_t> bytes(f.data.begin() + 1, f.data.begin() + f.length);
  bytes.push_back(data_id);
  return f.data[0] == crc8h2f_bitwise(bytes);
}

std::uint8_t data_id_of(const anglegw::dbc::Database& db, const char* name) {
  const anglegw::dbc::Message* m = db.find_message(name);
  if (m == nullptr) return 0;
  const anglegw::dbc::AttributeValue* v = db.attribute(*m, "DataID");
  return v == nullptr ? 0 : static_cast<std::uint8_t>(anglegw::dbc::attribute_as_int(*v).value_or(0));
}

std::vector<std::vector<std::string>> read_csv(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream s(line);
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

std::vector<anglegw::protocol::LogRecord> read_candump(const fs::path& path) {
  std::vector<anglegw::protocol::LogRecord> records;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    auto r = anglegw::protocol::parse_candump_line(line);
    EXPECT_TRUE(r.has_value()) << "unparsable candump line: " << line;
    if (r) records.push_back(*r);
  }
  return records;
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Fails (never skips) when there is no vcan0 or no candump.
void require_vcan() {
  ASSERT_TRUE(fs::exists(fs::path("/sys/class/net") / kIface))
      << kIface << " not found: run inside vcan-scripts/uml-run.sh (or vcan-run.sh)";
  ASSERT_EQ(std::system("command -v candump > /dev/null"), 0) << "candump (can-utils) not found";
}

struct Capture {
  std::vector<anglegw::protocol::LogRecord> records;
  std::vector<std::vector<std::string>> truth;
  nlohmann::json summary;
  int rc = -1;
};

Capture simulate_and_capture(const std::string& args, const TempDir& dir) {
  Capture c;
  const fs::path dump = dir.path / "candump.log";
  const fs::path truth = dir.path / "truth.csv";
  const fs::path summary = dir.path / "summary.json";
  Candump candump(kIface, dump);
  EXPECT_TRUE(candump.started());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // let candump bind (UML is slow)
  EXPECT_TRUE(candump.running()) << "candump exited early: " << slurp(dump);
  const std::string command = anglegw::test::cli_path().string() + " simulate --iface " + kIface + " --json --truth " +
                              truth.string() + " " + args + " > " + summary.string();
  const int status = std::system(command.c_str());
  c.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(candump.stop(), 0);
  c.records = read_candump(dump);
  c.truth = read_csv(truth);
  const std::string text = slurp(summary);
  c.summary = nlohmann::json::parse(text, nullptr, false);
  EXPECT_FALSE(c.summary.is_discarded()) << "summary: " << text;
  return c;
}

TEST(simulator_vcan, CandumpDecodesToTheTruth) {
  ASSERT_NO_FATAL_FAILURE(require_vcan());
  TempDir dir;
  const Capture c = simulate_and_capture("--rate 200 --duration 2 --seed 77 --motion sine --sweep-turns 1 --sweep-period 2", dir);
  ASSERT_EQ(c.rc, 0);
  auto db = anglegw::dbc::load_file(anglegw::test::source_dir() / "dbc" / "anglegw.dbc");
  ASSERT_TRUE(db.has_value());
  const anglegw::dbc::Codec codec(*db);
  const anglegw::dbc::MessageCodec* raw = codec.find(0xA0, false);
  ASSERT_NE(raw, nullptr);
  const anglegw::dbc::Message& m = raw->message();
  const auto ix = static_cast<std::size_t>(m.find_signal("X_RAW"));
  const auto iy = static_cast<std::size_t>(m.find_signal("Y_RAW"));
  const auto it = static_cast<std::size_t>(m.find_signal("TEMPERATURE"));
  const auto ic = static_cast<std::size_t>(m.find_signal("COUNTER"));
  const std::uint8_t data_id = data_id_of(*db, "SENSOR_RAW");

  std::vector<anglegw::protocol::LogRecord> sensor;
  for (const auto& r : c.records)
    if (r.frame.id == 0xA0 && !r.frame.extended) sensor.push_back(r);
  ASSERT_EQ(c.truth.size(), 400u);
  ASSERT_EQ(sensor.size(), c.truth.size()) << "every frame sent must reach candump";
  EXPECT_EQ(c.summary["sent"], 400);
  EXPECT_EQ(c.summary["send_dropped"], 0);

  std::array<anglegw::dbc::DecodedSignal, 16> out{};
  double max_offset_s = 0.0;
  for (std::size_t i = 0; i < sensor.size(); ++i) {
    const auto& row = c.truth[i];
    ASSERT_GE(row.size(), 6u);
    EXPECT_EQ(sensor[i].interface_name(), kIface);
    EXPECT_TRUE(e2e_ok(sensor[i].frame, data_id)) << "frame " << i;
    ASSERT_TRUE(raw->decode(sensor[i].frame.payload(), out).complete());
    EXPECT_EQ(std::stod(row[2]), out[ix].physical.as_double()) << "x_raw, frame " << i;
    EXPECT_EQ(std::stod(row[3]), out[iy].physical.as_double()) << "y_raw, frame " << i;
    EXPECT_NEAR(std::stod(row[4]), out[it].physical.as_double(), 1e-9) << "temperature, frame " << i;
    EXPECT_EQ(std::stod(row[5]), out[ic].physical.as_double()) << "counter, frame " << i;
    // Kernel receive time against the scheduled time (wall clock epoch at start).
    const double received = static_cast<double>(sensor[i].frame.timestamp_ns) / 1e9;
    max_offset_s = std::max(max_offset_s, std::fabs(received - std::stod(row[0])));
  }
  // Real-time pacing: the frames span the simulated 1.995 s, not less (no burst) and not much more.
  const double span = static_cast<double>(sensor.back().frame.timestamp_ns - sensor.front().frame.timestamp_ns) / 1e9;
  EXPECT_GT(span, 1.98);
  EXPECT_LT(span, 2.3);
  EXPECT_LT(max_offset_s, 0.3) << "frames left far from their scheduled times";
}

TEST(simulator_vcan, SteppingBenchAndFaultsOnTheWire) {
  ASSERT_NO_FATAL_FAILURE(require_vcan());
  TempDir dir;
  // 100 SENSOR_RAW_2 + 100 REF_ANGLE_2 frames per second.
  const Capture c = simulate_and_capture(
      "--sensor 2 --rate 100 --duration 2 --bench stepping --positions 12 --dwell 0.12 --move 0.035"
      " --fault bad_crc@0.3:2 --fault repeated@0.6 --fault dropped@0.9:2 --fault counter_gap@1.2:5"
      " --fault saturated@1.5:3",
      dir);
  ASSERT_EQ(c.rc, 0);
  auto db = anglegw::dbc::load_file(anglegw::test::source_dir() / "dbc" / "anglegw.dbc");
  ASSERT_TRUE(db.has_value());
  const std::uint8_t sensor_id = data_id_of(*db, "SENSOR_RAW_2");
  const std::uint8_t ref_id = data_id_of(*db, "REF_ANGLE_2");
  std::size_t sensor = 0, ref = 0, in_position = 0, bad_crc = 0, repeated = 0, gaps = 0, lost = 0;
  int last_counter = -1;
  std::vector<std::uint8_t> last_payload;
  for (const auto& r : c.records) {
    if (r.frame.id == 0xC1) {
      ++ref;
      EXPECT_EQ(r.frame.length, 6);
      EXPECT_TRUE(e2e_ok(r.frame, ref_id));
      in_position += (r.frame.data[1] & 0x10) != 0 ? 1 : 0;
      continue;
    }
    if (r.frame.id != 0xA1) continue;
    ++sensor;
    if (!e2e_ok(r.frame, sensor_id)) {
      ++bad_crc;
    } else {
      std::vector<std::uint8_t> payload(r.frame.data.begin(), r.frame.data.begin() + r.frame.length);
      const int counter = r.frame.data[1] & 0x0F;
      if (payload == last_payload) {
        ++repeated;
        continue;
      }
      if (last_counter >= 0) {
        const int d = (counter - last_counter + 16) % 16;
        if (d != 1) {
          ++gaps;
          lost += static_cast<std::size_t>(d - 1);
        }
      }
      last_counter = counter;
      last_payload = payload;
    }
  }
  EXPECT_EQ(sensor, c.truth.size());
  EXPECT_EQ(sensor, 200u - 2u + 1u);
  EXPECT_EQ(ref, c.summary["reference_frames"].get<std::size_t>());
  EXPECT_GE(ref, 200u);
  EXPECT_GT(in_position, 100u);
  const auto& faults = c.summary["faults"];
  EXPECT_EQ(bad_crc, faults["bad_crc"].get<std::size_t>());
  EXPECT_EQ(bad_crc, 2u);
  EXPECT_EQ(repeated, faults["repeated"].get<std::size_t>());
  EXPECT_EQ(faults["dropped"], 2);
  EXPECT_EQ(faults["counter_gap"], 1);
  EXPECT_EQ(faults["saturated"], 3);
  EXPECT_EQ(c.summary["counter_values_skipped"], 5);
  // Seen from the wire (bad-CRC frames skipped, so their counters count as gaps too):
  // 2 bad CRC + 2 dropped + 5 skipped values missing from the sequence.
  EXPECT_EQ(lost, 2u + 2u + 5u);
  EXPECT_EQ(gaps, 3u);
}

}  // namespace
