// The gateway end to end on vcan: `anglegw simulate --iface vcan0` → `anglegw run --iface-in vcan0
// --iface-out vcan1` → `candump -L vcan1` → decoded with our codec against the simulator's --truth.
// Also: live output equals the replay of the recorded input, E2E of every output frame checked by an
// independent CRC, simulator faults counted in --stats and flagged, commands over vcan, interface
// down/up, SIGHUP and SIGTERM. Runs natively or inside User-Mode Linux (≤ 200 frames/s); without
// vcan it fails (VcanTest), never skips.

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "anglegw/sim/simulator.hpp"
#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "gateway_harness.hpp"
#include "test_paths.hpp"
#include "vcan_support.hpp"

namespace {

namespace fs = std::filesystem;
using anglegw::protocol::Frame;
using anglegw::protocol::LogRecord;
using anglegw::protocol::MessageSlot;
using anglegw::protocol::Role;
using anglegw::test::read_text;
using anglegw::test::shell;

constexpr std::uint32_t kSensorRaw = 0xA0, kAngleOut = 0xB0, kGwStatus = 0x300, kCalibParams = 0x310,
                        kCalibAck = 0x6C8;

// A child process with its pid (for SIGHUP and liveness); SIGTERM and reaped when destroyed.
class Process {
 public:
  Process(std::vector<std::string> argv, const fs::path& out, const fs::path& err) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err_fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out_fd, 1);
      ::dup2(err_fd, 2);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      ::_exit(127);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      wait(5000);
    }
  }
  [[nodiscard]] bool running() {
    if (pid_ <= 0 || done_) return false;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      done_ = true;
      code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    return !done_;
  }
  void signal(int number) {
    if (running()) ::kill(pid_, number);
  }
  // Exit code (128 + signal when killed); -1 on timeout (then killed).
  int wait(int timeout_ms = 20000) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (running()) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(pid_, SIGKILL);
        int status = 0;
        ::waitpid(pid_, &status, 0);
        done_ = true;
        return code_ = -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return code_;
  }
  int stop(int number = SIGTERM, int timeout_ms = 20000) {
    signal(number);
    return wait(timeout_ms);
  }

 private:
  pid_t pid_ = -1;
  bool done_ = false;
  int code_ = -1;
};

std::vector<LogRecord> read_log(const fs::path& path) {
  std::vector<LogRecord> records;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '(') continue;
    auto r = anglegw::protocol::parse_candump_line(line);
    EXPECT_TRUE(r.has_value()) << "unparsable candump line: " << line;
    if (r) records.push_back(*r);
  }
  return records;
}

std::vector<LogRecord> with_id(const std::vector<LogRecord>& records, std::uint32_t id) {
  std::vector<LogRecord> selected;
  for (const auto& r : records)
    if (r.frame.id == id && !r.frame.extended) selected.push_back(r);
  return selected;
}

struct TruthRow {
  double angle_deg = 0;
  std::string fault;
};

std::vector<TruthRow> read_truth(const fs::path& path) {
  std::vector<TruthRow> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream s(line);
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (cells.size() < 2) continue;
    rows.push_back({std::stod(cells[1]), cells.size() >= 8 ? cells[7] : std::string()});
  }
  return rows;
}

// The last JSON line of a --stats output.
nlohmann::json last_stats(const fs::path& path) {
  std::istringstream text(read_text(path));
  std::string line, last;
  while (std::getline(text, line))
    if (!line.empty() && line[0] == '{') last = line;
  auto j = nlohmann::json::parse(last, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << "no --stats line in " << path;
  return j;
}

// The shipped DBC's roles, for decoding outputs and sealing commands like a tester.
struct Codec {
  std::unique_ptr<anglegw::dbc::LoadedDbc> dbc;
  std::unique_ptr<anglegw::protocol::ResolvedRoles> roles;
  Codec() {
    auto loaded = anglegw::dbc::load_dbc("", false);
    EXPECT_TRUE(loaded);
    dbc = std::move(loaded.value());
    auto resolved = anglegw::protocol::ResolvedRoles::resolve(
        anglegw::protocol::default_role_map(1),
        std::vector<anglegw::protocol::DbcSource>{{"anglegw.dbc", &dbc->database, &dbc->codec}});
    EXPECT_TRUE(resolved);
    roles = std::make_unique<anglegw::protocol::ResolvedRoles>(std::move(resolved.value()));
  }
  [[nodiscard]] anglegw::test::AngleOut decode(const Frame& frame) const {
    anglegw::test::AngleOut a;
    a.timestamp_ns = frame.timestamp_ns;
    a.angle_deg = roles->read(Role::kAngle, frame.payload()).value_or(NAN);
    auto flag = [&](Role role) { return roles->read(role, frame.payload()).value_or(0) != 0; };
    a.valid = flag(Role::kAngleValid);
    a.calibrated = flag(Role::kCalibrated);
    a.online_active = flag(Role::kOnlineActive);
    a.signal_fault = flag(Role::kSignalFault);
    a.input_error = flag(Role::kInputError);
    a.turn_unknown = flag(Role::kTurnUnknown);
    return a;
  }
  [[nodiscard]] std::uint8_t data_id(MessageSlot slot) const { return roles->message(slot)->e2e.data_id; }
};

// Independent E2E check of every gateway frame: CRC-8H2F (the harness's bitwise reference) with the
// message's DataID, and the alive counter +1 per frame of each message.
void expect_e2e(const std::vector<LogRecord>& records, const Codec& codec) {
  const std::map<std::uint32_t, MessageSlot> slots{{kAngleOut, MessageSlot::kAngleOut},
                                                   {kGwStatus, MessageSlot::kGwStatus},
                                                   {kCalibParams, MessageSlot::kCalibParams},
                                                   {kCalibAck, MessageSlot::kCalibAck}};
  std::map<std::uint32_t, int> last_counter;
  std::size_t checked = 0;
  for (const auto& r : records) {
    const auto slot = slots.find(r.frame.id);
    if (slot == slots.end()) continue;
    const std::uint8_t expected = anglegw::test::reference_crc8h2f(r.frame.data.data() + 1, r.frame.length - 1u,
                                                                   codec.data_id(slot->second));
    ASSERT_EQ(r.frame.data[0], expected) << "CRC of 0x" << std::hex << r.frame.id;
    const int counter = r.frame.data[1] & 0x0F;
    auto it = last_counter.find(r.frame.id);
    if (it != last_counter.end()) {
      ASSERT_EQ(counter, (it->second + 1) % 16) << "counter of 0x" << std::hex << r.frame.id;
    }
    last_counter[r.frame.id] = counter;
    ++checked;
  }
  EXPECT_GT(checked, 0u);
  EXPECT_TRUE(last_counter.count(kGwStatus) && last_counter.count(kCalibParams)) << "cyclic frames were sent";
}

// `candump -L IFACE` with stdout to a file, stopped with SIGINT (it then flushes and exits 0).
class Candump {
 public:
  Candump(const std::string& iface, const fs::path& out)
      : process_({"candump", "-L", iface}, out, out.string() + ".err") {}
  int stop() { return process_.stop(SIGINT, 5000); }
  bool running() { return process_.running(); }

 private:
  Process process_;
};

class GatewayVcan : public anglegw::test::VcanTest {
 protected:
  void SetUp() override {
    VcanTest::SetUp();
    if (HasFatalFailure()) return;
    ASSERT_EQ(shell("command -v candump > /dev/null"), 0) << "candump (can-utils) not found";
    dir_ = anglegw::test::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override {
    VcanTest::TearDown();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // Starts `anglegw run --iface-in vcan0 --iface-out vcan1 --calib STORE --stats 0.5 ...` and waits
  // until its event loop runs.
  std::unique_ptr<Process> start_gateway(const std::vector<std::string>& extra = {}, bool stats_flag = true,
                                         const std::string& iface_out = "vcan1") {
    std::vector<std::string> argv{cli(), "run", "--iface-in", "vcan0", "--iface-out", iface_out, "--calib",
                                  store().string()};
    if (stats_flag) argv.insert(argv.end(), {"--stats", "0.5"});
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto gateway = std::make_unique<Process>(argv, dir_ / "gateway.out", dir_ / "gateway.err");
    const bool up = anglegw::test::wait_until(
        [&] { return read_text(dir_ / "gateway.err").find("running:") != std::string::npos || !gateway->running(); },
        std::chrono::milliseconds(15000));
    EXPECT_TRUE(up && gateway->running()) << "the gateway did not start:\n" << read_text(dir_ / "gateway.err");
    return gateway;
  }
  // A gateway with the harness's command key (dir_/command.key) on a store calibrated with the
  // default simulator's truth.
  std::unique_ptr<Process> start_keyed_gateway(const std::string& iface_out = "vcan1") {
    auto simulator = anglegw::test::make_simulator(anglegw::sim::SimulatorConfig{});
    EXPECT_TRUE(anglegw::calib::save_calibration(store(), anglegw::test::truth_calibration(simulator, {25.0})));
    return start_gateway({"--command-key", anglegw::test::write_key_file(dir_ / "command.key").string()}, true,
                         iface_out);
  }
  // `anglegw simulate --iface vcan0 --rate 200 --truth truth.csv ARGS` in real time.
  int simulate(const std::string& args) {
    const std::string command = cli() + " simulate --iface vcan0 --rate 200 --truth " + (dir_ / "truth.csv").string() +
                                " " + args + " > " + (dir_ / "simulate.out").string() + " 2>&1";
    std::printf("%s\n", command.c_str());
    return shell(command);
  }
  static std::string cli() { return anglegw::test::cli_path().string(); }
  [[nodiscard]] fs::path store() const { return dir_ / "calib.json"; }
  static void settle() { std::this_thread::sleep_for(std::chrono::milliseconds(1500)); }  // candump binds (UML)

  fs::path dir_;
};

// A simulator configuration the CLI and the test agree on (written as TOML for --config).
anglegw::sim::SimulatorConfig parse_sim(const std::string& toml) {
  auto parsed = anglegw::sim::parse_simulator_config(toml);
  EXPECT_TRUE(parsed) << (parsed ? "" : parsed.error().message);
  return parsed.value();
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

struct LiveRun {
  std::vector<LogRecord> inputs, outputs;  // candump of vcan0 and vcan1
  std::vector<anglegw::test::AngleOut> angles;
  std::vector<TruthRow> truth;
  int gateway_exit = -1;
};

TEST_F(GatewayVcan, CalibratedSensorFollowsTheTruthAndReplayEqualsLive) {
  const std::string toml =
      "[simulator]\nseed = 71\nrate_hz = 200.0\nduration_s = 4.0\n[motion]\nprofile = \"constant\"\nspeed_deg_s = 90.0\n";
  write_file(dir_ / "sim.toml", toml);
  auto simulator = anglegw::test::make_simulator(parse_sim(toml));
  ASSERT_TRUE(anglegw::calib::save_calibration(store(), anglegw::test::truth_calibration(simulator, {25.0})));
  fs::copy_file(store(), dir_ / "calib-before.json");
  Codec codec;
  LiveRun run;
  {
    Candump out("vcan1", dir_ / "vcan1.log");
    Candump in("vcan0", dir_ / "vcan0.log");
    settle();
    auto gateway = start_gateway();
    ASSERT_EQ(simulate("--config " + (dir_ / "sim.toml").string()), 0) << read_text(dir_ / "simulate.out");
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    EXPECT_EQ(out.stop(), 0);
    EXPECT_EQ(in.stop(), 0);
    run.gateway_exit = gateway->stop(SIGTERM);
  }
  EXPECT_EQ(run.gateway_exit, 0) << "SIGTERM: graceful exit\n" << read_text(dir_ / "gateway.err");
  run.inputs = read_log(dir_ / "vcan0.log");
  run.outputs = read_log(dir_ / "vcan1.log");
  run.truth = read_truth(dir_ / "truth.csv");
  const auto raw = with_id(run.inputs, kSensorRaw);
  const auto angle_frames = with_id(run.outputs, kAngleOut);
  ASSERT_EQ(run.truth.size(), 800u);
  ASSERT_EQ(raw.size(), run.truth.size());
  ASSERT_EQ(angle_frames.size(), raw.size()) << "one ANGLE_OUT per SENSOR_RAW, none lost";
  for (const auto& f : angle_frames) run.angles.push_back(codec.decode(f.frame));
  for (std::size_t i = 0; i < run.angles.size(); ++i) run.angles[i].truth_deg = run.truth[i].angle_deg;
  const auto stats = anglegw::test::error_stats(run.angles, 0, run.angles.size());
  std::printf("calibrated: rms %.4f°, peak %.4f° over %zu frames\n", stats.rms, stats.peak, stats.count);
  EXPECT_EQ(stats.count, run.angles.size()) << "every output valid";
  EXPECT_LT(stats.rms, 0.03);
  EXPECT_LT(stats.peak, 0.12);
  for (const auto& a : run.angles) EXPECT_TRUE(a.calibrated);
  expect_e2e(run.outputs, codec);

  // --stats counted what happened; SIGTERM flushed the very last angle to the store.
  const auto j = last_stats(dir_ / "gateway.out");
  EXPECT_EQ(j["sensors"][0]["received"].get<std::size_t>(), raw.size());
  EXPECT_EQ(j["sensors"][0]["sent"].get<std::size_t>(), raw.size());
  auto stored = anglegw::calib::load_calibration(store());
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_TRUE(stored->calibration.has_turn_state);
  EXPECT_TRUE(stored->calibration.clean_stop) << "SIGTERM is a clean stop";
  EXPECT_NEAR(stored->calibration.angle_deg, run.angles.back().angle_deg, 0.002) << "store flushed at SIGTERM";

  // The recorded input replayed offline (from the store as it was) gives the same payloads.
  const std::string replay = cli() + " run --replay " + (dir_ / "vcan0.log").string() + " --output " +
                             (dir_ / "replay.log").string() + " --iface-out vcan1 --calib " +
                             (dir_ / "calib-before.json").string() + " 2> " + (dir_ / "replay.err").string();
  ASSERT_EQ(shell(replay), 0) << read_text(dir_ / "replay.err");
  const auto replayed = with_id(read_log(dir_ / "replay.log"), kAngleOut);
  ASSERT_EQ(replayed.size(), angle_frames.size());
  for (std::size_t i = 0; i < replayed.size(); ++i) {
    ASSERT_TRUE(std::equal(replayed[i].frame.data.begin(), replayed[i].frame.data.begin() + 8,
                           angle_frames[i].frame.data.begin()))
        << "ANGLE_OUT " << i << ": live and replay payloads differ";
    EXPECT_EQ(replayed[i].frame.timestamp_ns, raw[i].frame.timestamp_ns);
  }
}

TEST_F(GatewayVcan, UncalibratedSensorAdaptsOnline) {
  Codec codec;
  std::vector<LogRecord> outputs;
  {
    Candump out("vcan1", dir_ / "vcan1.log");
    settle();
    auto gateway = start_gateway();  // no store: uncalibrated, online adaptation (RLS)
    ASSERT_EQ(simulate("--seed 72 --duration 7 --motion constant --speed 180 --offset-x 400 --offset-y -300 "
                       "--amplitude-y 9200 --phase-y 3"),
              0)
        << read_text(dir_ / "simulate.out");
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    EXPECT_EQ(out.stop(), 0);
    EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
  }
  const auto truth = read_truth(dir_ / "truth.csv");
  const auto frames = with_id(read_log(dir_ / "vcan1.log"), kAngleOut);
  ASSERT_EQ(truth.size(), 1400u);
  ASSERT_EQ(frames.size(), truth.size());
  std::vector<anglegw::test::AngleOut> angles;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    angles.push_back(codec.decode(frames[i].frame));
    angles.back().truth_deg = truth[i].angle_deg;
  }
  EXPECT_FALSE(angles.front().valid) << "uncalibrated: not valid before the first online estimate";
  EXPECT_FALSE(angles.front().calibrated);
  for (const auto& a : angles) {
    if (a.calibrated) break;
    ASSERT_FALSE(a.valid);
  }
  EXPECT_TRUE(angles.back().calibrated);
  EXPECT_TRUE(angles.back().online_active);
  const auto after = anglegw::test::error_stats(angles, 1000, angles.size(), true);  // after 2.5 turns
  std::printf("online: after rms %.4f° peak %.4f°\n", after.rms, after.peak);
  EXPECT_GT(after.count, 350u);
  EXPECT_LT(after.rms, 0.05);
  EXPECT_LT(after.peak, 0.2);
}

TEST_F(GatewayVcan, TemperatureRampWithATwoPointTable) {
  const std::string toml =
      "[simulator]\nseed = 73\nrate_hz = 200.0\nduration_s = 4.0\n[motion]\nprofile = \"constant\"\n"
      "speed_deg_s = 90.0\n[temperature]\nprofile = \"ramp\"\nramp_from_c = -20.0\nramp_to_c = 85.0\n"
      "ramp_duration_s = 4.0\n[drift]\noffset_x_per_c = 2.0\namplitude_y_rel_per_c = -0.0008\n";
  write_file(dir_ / "sim.toml", toml);
  auto simulator = anglegw::test::make_simulator(parse_sim(toml));
  ASSERT_TRUE(anglegw::calib::save_calibration(store(), anglegw::test::truth_calibration(simulator, {-20.0, 85.0})));
  Codec codec;
  {
    Candump out("vcan1", dir_ / "vcan1.log");
    settle();
    auto gateway = start_gateway({"--online", "off"});
    ASSERT_EQ(simulate("--config " + (dir_ / "sim.toml").string()), 0) << read_text(dir_ / "simulate.out");
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    EXPECT_EQ(out.stop(), 0);
    EXPECT_EQ(gateway->stop(SIGTERM), 0);
  }
  const auto truth = read_truth(dir_ / "truth.csv");
  const auto frames = with_id(read_log(dir_ / "vcan1.log"), kAngleOut);
  ASSERT_EQ(truth.size(), 800u);
  ASSERT_EQ(frames.size(), truth.size());
  std::vector<anglegw::test::AngleOut> angles;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    angles.push_back(codec.decode(frames[i].frame));
    angles.back().truth_deg = truth[i].angle_deg;
  }
  const auto stats = anglegw::test::error_stats(angles, 0, angles.size());
  std::printf("ramp: rms %.4f°, peak %.4f°\n", stats.rms, stats.peak);
  EXPECT_EQ(stats.count, angles.size());
  EXPECT_LT(stats.rms, 0.03);
  EXPECT_LT(stats.peak, 0.12);
}

TEST_F(GatewayVcan, SimulatorFaultsAreCountedAndFlagged) {
  auto simulator = anglegw::test::make_simulator(anglegw::sim::SimulatorConfig{});
  ASSERT_TRUE(anglegw::calib::save_calibration(store(), anglegw::test::truth_calibration(simulator, {25.0})));
  Codec codec;
  {
    Candump in("vcan0", dir_ / "vcan0.log");
    Candump out("vcan1", dir_ / "vcan1.log");
    settle();
    auto gateway = start_gateway();
    ASSERT_EQ(simulate("--seed 74 --duration 4 --motion constant --speed 60 --fault bad_crc@0.5:2 --fault repeated@1.0 "
                       "--fault dropped@1.5:2 --fault counter_gap@2.0:2 --fault saturated@2.3:3 "
                       "--fault magnet_loss@2.6:3 --fault stuck@3.0:150"),
              0)
        << read_text(dir_ / "simulate.out");
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // one more --stats line
    EXPECT_EQ(out.stop(), 0);
    EXPECT_EQ(in.stop(), 0);
    EXPECT_EQ(gateway->stop(SIGTERM), 0);
  }
  const auto truth = read_truth(dir_ / "truth.csv");
  const auto frames = with_id(read_log(dir_ / "vcan1.log"), kAngleOut);
  ASSERT_EQ(frames.size(), truth.size()) << "faulty frames yield an ANGLE_OUT too";
  // Silences the counter cannot explain: the sender (a process of the same one-CPU UML) really
  // paused longer than (counter_max_delta 3 + 1.5) cycles of 5 ms, seen in the kernel's receive
  // times. The gateway must resynchronise there and only there.
  const auto inputs = with_id(read_log(dir_ / "vcan0.log"), kSensorRaw);
  ASSERT_EQ(inputs.size(), truth.size());
  int silences = 0;
  for (std::size_t i = 1; i < inputs.size(); ++i) {
    if (inputs[i].frame.timestamp_ns - inputs[i - 1].frame.timestamp_ns > 4'500'000 * 5) ++silences;
  }
  std::map<std::string, std::size_t> faulty, invalid;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (truth[i].fault.empty()) continue;
    ++faulty[truth[i].fault];
    if (!codec.decode(frames[i].frame).valid) ++invalid[truth[i].fault];
  }
  for (const char* kind : {"bad_crc", "repeated", "saturated", "magnet_loss"}) {
    EXPECT_GT(faulty[kind], 0u) << kind;
    EXPECT_EQ(invalid[kind], faulty[kind]) << kind << ": every faulty frame has ANGLE_VALID = 0";
  }
  EXPECT_GE(invalid["stuck"], 45u) << "stuck x/y flagged after 100 frames";
  const auto j = last_stats(dir_ / "gateway.out")["sensors"][0];
  std::printf("%s\n", j.dump().c_str());
  EXPECT_EQ(j["received"].get<std::size_t>(), truth.size());
  EXPECT_EQ(j["rejected_crc"].get<int>(), 2);
  EXPECT_EQ(j["rejected_repeated"].get<int>(), 1);
  EXPECT_EQ(j["lost"].get<int>(), 2 + 2 + 2) << "2 behind the bad CRCs + 2 dropped + 2 counter values skipped";
  EXPECT_LE(j["resync"].get<int>(), silences) << "every gap but a real silence is explained by the counter";
  std::printf("sender silences beyond the counter's reach: %d; resyncs %d\n", silences, j["resync"].get<int>());
  EXPECT_EQ(j["status_faults"].get<int>(), 3 + 3) << "saturated + magnet loss";
  EXPECT_GE(j["stuck_faults"].get<int>(), 45);
  EXPECT_LE(j["stuck_faults"].get<int>(), 52);
}

// Sends sensor frames from an in-process simulator at 200 Hz on vcan0 while `during(t_s)` runs each
// loop; collects what the gateway sends on vcan1.
struct Traffic {
  std::size_t sent = 0;
  std::vector<Frame> received;
};

template <typename During>
Traffic drive(double duration_s, double start_deg, During during) {
  anglegw::sim::SimulatorConfig config;
  config.seed = 75;
  config.rate_hz = 200.0;
  config.duration_s = duration_s;
  config.motion.kind = anglegw::sim::MotionKind::kStandstill;
  config.motion.start_deg = start_deg;
  auto simulator = anglegw::test::make_simulator(config);
  anglegw::protocol::TransportOptions tx_options;
  tx_options.interface = "vcan0";
  tx_options.receive_nothing = true;
  tx_options.receive_error_frames = false;
  anglegw::protocol::TransportOptions rx_options;
  rx_options.interface = "vcan1";
  rx_options.receive_error_frames = false;
  auto tx = anglegw::protocol::Transport::open(tx_options);
  auto rx = anglegw::protocol::Transport::open(rx_options);
  Traffic traffic;
  EXPECT_TRUE(tx && rx);
  if (!tx || !rx) return traffic;
  const auto start = std::chrono::steady_clock::now();
  anglegw::sim::SimFrame sim;
  std::array<Frame, 64> batch{};
  while (simulator.next(sim)) {
    std::this_thread::sleep_until(start + std::chrono::nanoseconds(sim.time_ns));
    auto sent = tx->send(sim.frame);
    if (sent) traffic.sent += sent.value();
    for (;;) {
      auto got = rx->receive_batch(batch);
      if (!got || got.value() == 0) break;
      traffic.received.insert(traffic.received.end(), batch.begin(), batch.begin() + static_cast<std::ptrdiff_t>(*got));
    }
    during(static_cast<double>(sim.time_ns) * 1e-9, *tx);
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(800);
  while (std::chrono::steady_clock::now() < end) {
    auto got = rx->receive_wait(batch, 100);
    if (got && got.value() > 0)
      traffic.received.insert(traffic.received.end(), batch.begin(), batch.begin() + static_cast<std::ptrdiff_t>(*got));
  }
  return traffic;
}

std::size_t count_id(const std::vector<Frame>& frames, std::uint32_t id) {
  std::size_t n = 0;
  for (const auto& f : frames) n += f.id == id ? 1 : 0;
  return n;
}

TEST_F(GatewayVcan, CommandsOverVcanAreAcknowledgedAndEffective) {
  Codec codec;
  auto gateway = start_keyed_gateway();
  const auto authenticator = anglegw::test::test_authenticator();
  anglegw::protocol::E2eSealer sealer(codec.roles->message(MessageSlot::kCalibCmd)->e2e);
  auto command = [&](int value, int sequence, std::uint32_t freshness, bool corrupt) {
    Frame frame;
    EXPECT_TRUE(anglegw::protocol::write_command(*codec.roles, &authenticator, static_cast<std::uint8_t>(value),
                                                 static_cast<std::uint8_t>(sequence), freshness, frame));
    sealer.seal(frame.payload());
    if (corrupt) frame.data[0] ^= 0x5A;
    return frame;
  };
  // At rest at 50°: SET_ZERO (done), a corrupted one (refused E2E), SAVE (done), RESET_ONLINE (done),
  // each accepted one with the next freshness, a second or more apart (the write budget: 1/s).
  const std::vector<std::pair<double, Frame>> script{{1.0, command(1, 5, 1, false)},
                                                     {1.3, command(1, 6, 2, true)},
                                                     {2.15, command(4, 7, 2, false)},
                                                     {3.3, command(3, 8, 3, false)}};
  std::size_t next = 0;
  const Traffic traffic = drive(3.5, 50.0, [&](double t_s, anglegw::protocol::Transport& tx) {
    if (next < script.size() && t_s >= script[next].first) {
      EXPECT_TRUE(tx.send(script[next].second));
      ++next;
    }
  });
  EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
  std::vector<std::array<int, 3>> acks;
  for (const auto& f : traffic.received) {
    if (f.id != kCalibAck) continue;
    acks.push_back({static_cast<int>(codec.roles->read(Role::kAckCommand, f.payload()).value_or(-1)),
                    static_cast<int>(codec.roles->read(Role::kAckSequence, f.payload()).value_or(-1)),
                    static_cast<int>(codec.roles->read(Role::kAckResult, f.payload()).value_or(-1))});
  }
  ASSERT_EQ(acks.size(), 4u);
  EXPECT_EQ(acks[0], (std::array<int, 3>{1, 5, 0}));
  EXPECT_EQ(acks[1], (std::array<int, 3>{1, 6, 8})) << "REFUSED_E2E";
  EXPECT_EQ(acks[2], (std::array<int, 3>{4, 7, 0}));
  EXPECT_EQ(acks[3], (std::array<int, 3>{3, 8, 0}));
  // After SET_ZERO the angle reads 0; the store holds the zero.
  const Frame* last_angle = nullptr;
  for (const auto& f : traffic.received)
    if (f.id == kAngleOut) last_angle = &f;
  ASSERT_NE(last_angle, nullptr);
  EXPECT_NEAR(codec.decode(*last_angle).angle_deg, 0.0, 0.1);
  auto stored = anglegw::calib::load_calibration(store());
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_NEAR(stored->calibration.zero_offset_deg, 50.0, 0.1);
  EXPECT_EQ(read_text(fs::path(store().string() + ".freshness")), "3\n");
}

TEST_F(GatewayVcan, ACommandFloodLosesNoAngleOutAndWritesOffTheFramePath) {
  // Issue 13 item 2: 5,000 SAVE frames in 7 s made synchronous writes on the frame path and lost
  // 72 % of ANGLE_OUT. Here every sensor frame (1 kHz) is followed by a command at bus rate: fresh
  // SAVEs (authenticated, mostly beyond the write budget: REFUSED_BUSY), forgeries without the
  // key, replays of an accepted frame, and corrupted CRCs.
  Codec codec;
  auto gateway = start_keyed_gateway();
  const auto authenticator = anglegw::test::test_authenticator();
  anglegw::protocol::E2eSealer sealer(codec.roles->message(MessageSlot::kCalibCmd)->e2e);
  std::uint32_t freshness = 0;
  Frame captured;
  std::size_t commands = 0, sensor_sent = 0;
  const Traffic traffic = drive(4.0, 20.0, [&](double t_s, anglegw::protocol::Transport& tx) {
    ++sensor_sent;
    if (t_s < 0.3) return;
    for (int burst = 0; burst < 5; ++burst) {  // 5 commands per sensor frame: 1,000/s at UML's 200 Hz
      Frame frame;
      const auto kind = commands % 4;
      const auto sequence = static_cast<std::uint8_t>(commands);
      if (kind == 3 && captured.length != 0) {
        frame = captured;  // a replay: its E2E counter is old or resynchronises; its freshness is spent
      } else {
        const bool keyed = kind == 0;
        EXPECT_TRUE(anglegw::protocol::write_command(*codec.roles, keyed ? &authenticator : nullptr,
                                                     keyed ? 4 : 1, sequence, keyed ? ++freshness : 0, frame));
        sealer.seal(frame.payload());
        if (kind == 2) frame.data[0] ^= 0x5A;
        if (keyed && captured.length == 0) captured = frame;
      }
      if (tx.send(frame)) ++commands;
    }
  });
  EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
  const auto stats = last_stats(dir_ / "gateway.out");
  const auto sensor = stats["sensors"][0];
  const std::size_t angle_out = count_id(traffic.received, kAngleOut);
  std::size_t done = 0, auth_refusals = 0;
  for (const auto& f : traffic.received) {
    if (f.id != kCalibAck) continue;
    const auto result = codec.roles->read(Role::kAckResult, f.payload()).value_or(-1);
    done += result == static_cast<double>(anglegw::gateway::CommandResult::kDone) ? 1 : 0;
    auth_refusals += result == static_cast<double>(anglegw::gateway::CommandResult::kRefusedAuth) ? 1 : 0;
  }
  std::printf("flood: %zu sensor frames, %zu commands; %zu ANGLE_OUT; %zu DONE, %zu REFUSED_AUTH answers, "
              "%llu refused auth, %llu store writes (%llu off the writer thread), kernel dropped %llu\n",
              sensor_sent, commands, angle_out, done, auth_refusals,
              static_cast<unsigned long long>(sensor["commands_refused_auth"].get<std::uint64_t>()),
              static_cast<unsigned long long>(stats["store_writes"].get<std::uint64_t>()),
              static_cast<unsigned long long>(stats["store_writes_off_writer_thread"].get<std::uint64_t>()),
              static_cast<unsigned long long>(stats["input"]["kernel_dropped"].get<std::uint64_t>()));
  EXPECT_GT(commands, 3000u);
  EXPECT_EQ(angle_out, sensor_sent) << "no ANGLE_OUT lost";
  EXPECT_EQ(stats["input"]["kernel_dropped"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(stats["store_writes_off_writer_thread"].get<std::uint64_t>(), 1u) << "only the start record";
  EXPECT_GE(done, 2u);
  EXPECT_LE(done, 5u) << "accepted commands: at most one a second";
  EXPECT_LE(stats["store_writes"].get<std::uint64_t>(), 2u + 5u) << "start, SAVEs (1/s), clean stop";
  EXPECT_GT(sensor["commands_refused_auth"].get<std::uint64_t>(), 600u);
  EXPECT_GT(sensor["acks_suppressed"].get<std::uint64_t>(), 1000u);
  EXPECT_LE(auth_refusals, 45u) << "REFUSED_AUTH and REFUSED_E2E answers: at most 10 a second together";
  EXPECT_EQ(read_text(fs::path(store().string() + ".freshness")).empty(), false);
}

TEST_F(GatewayVcan, AnglegwCommandAndThePythonExampleAreAnswered) {
  // `anglegw command` and docs/examples/anglegw_command.py against a running gateway: each learns
  // the freshness with a NOP and sends an authenticated SAVE; SET_ZERO without sensor frames is
  // refused (exit 1).
  auto gateway = start_keyed_gateway("vcan0");
  const fs::path key = dir_ / "command.key";
  std::string out;
  EXPECT_EQ(shell(cli() + " command --iface vcan0 --key " + key.string() + " --timeout 5 --json save", &out), 0) << out;
  const auto j = nlohmann::json::parse(out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << out;
  EXPECT_EQ(j["result"], "DONE");
  EXPECT_EQ(j["freshness"], 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // the write budget: one a second
  const std::string python = "/usr/bin/python3 " +  // Debian's, with python3-can (not a pyenv shim)
                              (anglegw::test::source_dir() / "docs" / "examples" / "anglegw_command.py").string();
  EXPECT_EQ(shell(python + " --iface vcan0 --key " + key.string() + " --timeout 5 save", &out), 0) << out;
  EXPECT_EQ(out, "DONE freshness 2\n");
  EXPECT_EQ(shell(cli() + " command --iface vcan0 --key " + key.string() + " --timeout 5 set-zero", &out), 1) << out;
  EXPECT_NE(out.find("REFUSED_NO_VALID_ANGLE"), std::string::npos) << out;
  EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
  // The refused SET_ZERO consumed freshness 3 in memory; the file is written by accepted commands.
  EXPECT_EQ(read_text(fs::path(store().string() + ".freshness")), "2\n");
}

TEST_F(GatewayVcan, InterfaceDownAndUpTheGatewayResumes) {
  auto gateway = start_gateway();
  std::size_t sent_after_up = 0;
  std::int64_t up_ns = 0;
  int phase = 0;
  const Traffic traffic = drive(3.0, 20.0, [&](double t_s, anglegw::protocol::Transport&) {
    if (phase == 0 && t_s >= 0.8) {
      EXPECT_EQ(shell("ip link set vcan0 down"), 0);
      phase = 1;
    } else if (phase == 1 && t_s >= 1.4) {
      EXPECT_EQ(shell("ip link set vcan0 up"), 0);
      up_ns = anglegw::test::realtime_ns();
      phase = 2;
    } else if (phase == 2) {
      ++sent_after_up;
    }
  });
  ASSERT_EQ(phase, 2);
  std::size_t after_up = 0;
  for (const auto& f : traffic.received)
    if (f.id == kAngleOut && f.timestamp_ns > up_ns) ++after_up;
  std::printf("sent %zu frames, %zu after up; %zu ANGLE_OUT after up\n", traffic.sent, sent_after_up, after_up);
  EXPECT_TRUE(gateway->running()) << "the gateway survived the interface going down";
  EXPECT_GT(sent_after_up, 200u);
  EXPECT_GE(after_up + 5, sent_after_up) << "frames after up are processed";
  EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
  const std::string log = read_text(dir_ / "gateway.err");
  EXPECT_NE(log.find("vcan0"), std::string::npos) << log;
}

TEST_F(GatewayVcan, SighupReloadsWithoutLosingFrames) {
  auto simulator = anglegw::test::make_simulator(anglegw::sim::SimulatorConfig{});
  ASSERT_TRUE(anglegw::calib::save_calibration(store(), anglegw::test::truth_calibration(simulator, {25.0})));
  auto gateway = start_gateway();
  bool hup = false;
  const Traffic traffic = drive(2.5, -70.0, [&](double t_s, anglegw::protocol::Transport&) {
    if (!hup && t_s >= 1.0) {
      gateway->signal(SIGHUP);
      hup = true;
    }
  });
  EXPECT_TRUE(gateway->running()) << "SIGHUP does not stop the gateway";
  const std::string log = read_text(dir_ / "gateway.err");
  EXPECT_NE(log.find("SIGHUP"), std::string::npos) << log;
  EXPECT_NE(log.find("reloaded"), std::string::npos) << log;
  EXPECT_EQ(traffic.sent, 500u);
  EXPECT_EQ(count_id(traffic.received, kAngleOut), traffic.sent) << "no frame lost across the reload";
  Codec codec;
  for (const auto& f : traffic.received) {
    if (f.id != kAngleOut) continue;
    const auto a = codec.decode(f);
    EXPECT_TRUE(a.valid);
    EXPECT_NEAR(a.angle_deg, -70.0, 0.1);
  }
  EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
}

// A step of the wall clock, for real: inside User-Mode Linux the test may set CLOCK_REALTIME (its
// own kernel's), by an hour; on a native vcan host by two seconds, given back at once after.
std::int64_t clock_step_ns() { return std::getenv("ANGLEGW_IN_UML") != nullptr ? 3'600'000'000'000 : 2'000'000'000; }

bool step_wall_clock(std::int64_t delta_ns) {
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  const std::int64_t stepped = std::int64_t{now.tv_sec} * 1'000'000'000 + now.tv_nsec + delta_ns;
  const timespec to{static_cast<time_t>(stepped / 1'000'000'000), static_cast<long>(stepped % 1'000'000'000)};
  return ::clock_settime(CLOCK_REALTIME, &to) == 0;
}

// NTP steps the wall clock back, then forward: the cyclic ANGLE_OUT go on at their rate, valid,
// and nothing looks like an input gap (the loop schedules and measures gaps on CLOCK_MONOTONIC).
TEST_F(GatewayVcan, WallClockStepsNeitherStopTheCyclicFramesNorLookLikeAGap) {
  auto simulator = anglegw::test::make_simulator(anglegw::sim::SimulatorConfig{});
  ASSERT_TRUE(anglegw::calib::save_calibration(store(), anglegw::test::truth_calibration(simulator, {25.0})));
  // Cyclic ANGLE_OUT every 10 ms; limits that the sender's stalls on one loaded UML CPU stay
  // within (a silence of 15.5 input cycles resyncs; an hour does).
  write_file(dir_ / "cyclic.toml",
             "[[sensor]]\nmode = \"cyclic\"\nstale_timeout_cycles = 40.0\ncounter_max_delta = 14\n");
  auto gateway = start_gateway({"--config", (dir_ / "cyclic.toml").string()});
  const std::int64_t step_ns = clock_step_ns();
  std::printf("wall-clock step: %lld s back at 1.0 s, forward at 2.0 s\n", static_cast<long long>(step_ns / 1'000'000'000));
  int phase = 0;
  const Traffic traffic = drive(3.0, 25.0, [&](double t_s, anglegw::protocol::Transport&) {
    if (phase == 0 && t_s >= 1.0) {
      EXPECT_TRUE(step_wall_clock(-step_ns)) << std::strerror(errno);
      phase = 1;
    } else if (phase == 1 && t_s >= 2.0) {
      EXPECT_TRUE(step_wall_clock(step_ns)) << std::strerror(errno);
      phase = 2;
    }
  });
  ASSERT_EQ(phase, 2);
  EXPECT_TRUE(gateway->running());
  EXPECT_EQ(gateway->stop(SIGTERM), 0) << read_text(dir_ / "gateway.err");
  Codec codec;
  std::size_t angles = 0, valid = 0, flagged = 0;
  for (const auto& f : traffic.received) {
    if (f.id != kAngleOut) continue;
    ++angles;
    const auto a = codec.decode(f);
    valid += a.valid ? 1 : 0;
    flagged += (a.input_error || a.turn_unknown) ? 1 : 0;
  }
  std::printf("%zu cyclic ANGLE_OUT over 3 s of input and 0.8 s after, %zu valid, %zu flagged\n", angles, valid,
              flagged);
  EXPECT_GE(angles, 360u) << "one per 10 ms of the loop's clock, through both steps";
  EXPECT_GE(valid, 290u) << "valid while the input runs (stale 200 ms after it stopped)";
  EXPECT_EQ(flagged, 0u) << "no INPUT_ERROR (resync) and no TURN_UNKNOWN";
  const auto j = last_stats(dir_ / "gateway.out")["sensors"][0];
  EXPECT_EQ(j["resync"].get<int>(), 0) << j.dump();
  EXPECT_EQ(j["received"].get<std::size_t>(), traffic.sent);
}

// Seen: `anglegw run --stats 0.5 | head -1` and `monitor … | head -1` were killed by SIGPIPE
// (exit 141) and the gateway did not persist its online state. A reader that goes away is a
// normal stop: stores saved, nothing more printed, exit 0.
TEST_F(GatewayVcan, AClosedStdoutIsANormalStopThatSavesTheState) {
  const fs::path rc = dir_ / "run.rc", first = dir_ / "first.txt", err = dir_ / "run.err";
  // The gateway's first --stats line comes after 1 s of sensor frames (online adaptation on): the
  // second write finds the pipe closed.
  const std::string gateway = "{ " + cli() + " run --iface-in vcan0 --iface-out vcan1 --calib " + store().string() +
                              " --stats 1 2> " + err.string() + "; echo $? > " + rc.string() + "; } | head -1 > " +
                              first.string();
  std::thread run([&] { EXPECT_EQ(shell("timeout 60 bash -c '" + gateway + "'"), 0); });
  settle();
  EXPECT_EQ(simulate("--duration 4 --motion constant --speed 360"), 0) << read_text(dir_ / "simulate.out");
  run.join();
  EXPECT_EQ(read_text(rc), "0\n") << read_text(err);
  const std::string line = read_text(first);
  EXPECT_EQ(line.rfind("{", 0), 0u) << line;
  EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << line;
  for (const char* message : {"Broken pipe", "reader went away", "[error]"})
    EXPECT_EQ(read_text(err).find(message), std::string::npos) << "no error message\n" << read_text(err);
  ASSERT_TRUE(fs::exists(store())) << "the online state was saved at the stop\n" << read_text(err);
  EXPECT_NE(read_text(store()).find("online"), std::string::npos) << read_text(store());

  const fs::path monitor_rc = dir_ / "monitor.rc", monitor_first = dir_ / "monitor.txt";
  const std::string monitor = "{ " + cli() + " monitor --iface vcan0 2> /dev/null; echo $? > " + monitor_rc.string() +
                              "; } | head -1 > " + monitor_first.string();
  std::thread watch([&] { EXPECT_EQ(shell("timeout 60 bash -c '" + monitor + "'"), 0); });
  settle();
  EXPECT_EQ(simulate("--duration 1"), 0) << read_text(dir_ / "simulate.out");
  watch.join();
  EXPECT_EQ(read_text(monitor_rc), "0\n");
  const std::string frame_line = read_text(monitor_first);
  EXPECT_EQ(std::count(frame_line.begin(), frame_line.end(), '\n'), 1) << frame_line;
}

// The loop's own keys apply at a SIGHUP: stats_interval_s (lines come faster) and log_level
// (info lines stop).
TEST_F(GatewayVcan, SighupAppliesStatsIntervalAndLogLevel) {
  write_file(dir_ / "gateway.toml", "[gateway]\nstats_interval_s = 0.5\nlog_level = \"info\"\n");
  auto gateway = start_gateway({"--config", (dir_ / "gateway.toml").string()}, /*stats_flag=*/false);
  const auto stats_lines = [&] {
    std::istringstream text(read_text(dir_ / "gateway.out"));
    std::size_t lines = 0;
    for (std::string line; std::getline(text, line);) lines += !line.empty() && line[0] == '{' ? 1 : 0;
    return lines;
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  const std::size_t before = stats_lines();
  write_file(dir_ / "gateway.toml", "[gateway]\nstats_interval_s = 0.1\nlog_level = \"warn\"\n");
  gateway->signal(SIGHUP);
  ASSERT_TRUE(anglegw::test::wait_until(
      [&] { return read_text(dir_ / "gateway.err").find("SIGHUP") != std::string::npos; }, std::chrono::milliseconds(5000)));
  const std::size_t at_reload = stats_lines();
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  const std::size_t after = stats_lines() - at_reload;
  EXPECT_EQ(gateway->stop(SIGTERM), 0);
  const std::string log = read_text(dir_ / "gateway.err");
  std::printf("stats lines: %zu in 2 s at 0.5 s, %zu in 2 s at 0.1 s\n", before, after);
  EXPECT_LE(before, 5u);
  EXPECT_GE(after, 3 * std::max<std::size_t>(before, 1)) << "the new stats_interval_s";
  EXPECT_EQ(log.find("reload refused"), std::string::npos) << log;
  EXPECT_NE(log.find("[info] running:"), std::string::npos) << "info before the reload";
  EXPECT_EQ(log.find("[info] signal 15: stopping"), std::string::npos) << "no info at warn level\n" << log;
}

// A reload that changes a key needing a restart is refused, naming it, and the gateway keeps
// running on its configuration.
TEST_F(GatewayVcan, SighupRefusesAnInterfaceChangeNamingTheKey) {
  // The interfaces from the file (flags would override it at every reload).
  write_file(dir_ / "gateway.toml", "[gateway]\niface_in = \"vcan0\"\niface_out = \"vcan1\"\n");
  std::vector<std::string> argv{cli(), "run", "--config", (dir_ / "gateway.toml").string(), "--calib", store().string()};
  auto gateway = std::make_unique<Process>(argv, dir_ / "gateway.out", dir_ / "gateway.err");
  ASSERT_TRUE(anglegw::test::wait_until(
      [&] { return read_text(dir_ / "gateway.err").find("running:") != std::string::npos || !gateway->running(); },
      std::chrono::milliseconds(15000)));
  write_file(dir_ / "gateway.toml", "[gateway]\niface_in = \"vcan1\"\niface_out = \"vcan1\"\n");
  gateway->signal(SIGHUP);
  ASSERT_TRUE(anglegw::test::wait_until(
      [&] { return read_text(dir_ / "gateway.err").find("reload refused") != std::string::npos; },
      std::chrono::milliseconds(5000)))
      << read_text(dir_ / "gateway.err");
  EXPECT_NE(read_text(dir_ / "gateway.err").find("[gateway] iface_in"), std::string::npos);
  EXPECT_TRUE(gateway->running()) << "refused: still running";
  EXPECT_EQ(gateway->stop(SIGTERM), 0);
}

}  // namespace
