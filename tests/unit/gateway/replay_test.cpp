// `anglegw run --replay IN --output OUT` through the built CLI: one ANGLE_OUT per SENSOR_RAW with
// the input frame's timestamp and the --iface-out name, payloads (and the cyclic frames) identical
// to the in-process harness for the same input, --merge interleaving the inputs in time order,
// a malformed line stopping the replay with file:line:col and exit code 1 (--skip-malformed: skipped,
// counted and reported, exit 0), the store never written.

#include <sys/wait.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "gateway_harness.hpp"
#include "test_paths.hpp"

namespace anglegw::gateway {
namespace {

namespace fs = std::filesystem;
using protocol::LogRecord;

constexpr std::uint32_t kSensorRawId = 0xA0;
constexpr std::uint32_t kAngleOutId = 0xB0;
constexpr std::uint64_t kSeed = 61;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int run_shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<LogRecord> read_log(const fs::path& path) {
  std::vector<LogRecord> records;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '(') continue;
    auto record = protocol::parse_candump_line(line);
    EXPECT_TRUE(record.has_value()) << "unparsable output line: " << line;
    if (record) records.push_back(*record);
  }
  return records;
}

bool same_payload(const protocol::Frame& a, const protocol::Frame& b) {
  return a.id == b.id && a.extended == b.extended && a.length == b.length &&
         std::equal(a.data.begin(), a.data.begin() + a.length, b.data.begin());
}

// The input: a calibrated sensor on a sine sweep with E2E faults, and two tester commands.
struct Fixture {
  test::TempDir dir;
  fs::path input = dir.path() / "in.log";
  fs::path store = dir.path() / "calib.json";
  fs::path key = test::write_key_file(dir.path() / "command.key");  // the harness's tester key
  std::size_t sensor_frames = 0;
  std::uint64_t bad_crc = 0;

  Fixture() {
    sim::SimulatorConfig config;
    config.seed = kSeed;
    config.duration_s = 2.0;
    config.motion.kind = sim::MotionKind::kSineSweep;
    config.motion.sweep_turns = 1.2;
    config.motion.sweep_period_s = 2.0;
    config.faults.push_back({sim::FaultKind::kBadCrc, 0.5, 2, 0.4, 3});
    config.faults.push_back({sim::FaultKind::kRepeated, 0.7, 1, 0.0, 1});
    std::printf("replay input: simulator seed %llu\n", static_cast<unsigned long long>(kSeed));
    auto simulator = test::make_simulator(config);
    EXPECT_TRUE(calib::save_calibration(store, test::truth_calibration(simulator, {25.0})));
    // Commands sealed by a tester (the builder harness only seals them; it never sees the frames).
    config::GatewayConfig builder_config;
    builder_config.calib_path = (dir.path() / "unused.json").string();
    test::GatewayHarness builder(builder_config, false);
    auto writer = protocol::LogWriter::open(input.string());
    EXPECT_TRUE(writer) << (writer ? "" : writer.error().message);
    sim::SimFrame sim;
    int commands = 0;
    while (simulator.next(sim)) {
      EXPECT_TRUE(writer->write(sim.frame, "vcan0"));
      ++sensor_frames;
      if ((commands == 0 && sim.time_ns >= 900'000'000) || (commands == 1 && sim.time_ns >= 1'300'000'000)) {
        const int command = commands == 0 ? static_cast<int>(Command::kClearZero) : static_cast<int>(Command::kNop);
        EXPECT_TRUE(writer->write(builder.command(1, command, 30 + commands, sim.frame.timestamp_ns + 200'000), "vcan0"));
        ++commands;
      }
    }
    EXPECT_TRUE(writer->close());
    bad_crc = simulator.fault_counts()[sim::FaultKind::kBadCrc];
    EXPECT_EQ(sensor_frames, simulator.summary().sensor_frames);
  }

  config::GatewayConfig config() const {
    config::GatewayConfig c;
    c.calib_path = store.string();
    c.command_key_file = key.string();
    return c;
  }

  // Runs `anglegw run --replay` with extra arguments; returns the exit code.
  int replay(const fs::path& in, const fs::path& out, const std::string& extra, const fs::path& stdout_path,
             const fs::path& stderr_path) const {
    const std::string command = test::cli_path().string() + " run --replay " + in.string() + " --output " +
                                out.string() + " --iface-out vcan7 --calib " + store.string() + " --command-key " + key.string() + " " + extra + " > " +
                                stdout_path.string() + " 2> " + stderr_path.string();
    return run_shell(command);
  }
};

// The in-process reference: the same log records through the harness.
test::GatewayHarness* reference_run(const Fixture& fixture, std::unique_ptr<test::GatewayHarness>& holder) {
  holder = std::make_unique<test::GatewayHarness>(fixture.config(), false);
  auto reader = protocol::LogReader::open(fixture.input.string());
  EXPECT_TRUE(reader);
  LogRecord record;
  for (;;) {
    auto next = reader->next(record);
    EXPECT_TRUE(next);
    if (!next || !next.value()) break;
    holder->feed(record.frame);
  }
  return holder.get();
}

TEST(Replay, OneAngleOutPerSensorFrameIdenticalToInProcess) {
  Fixture fixture;
  const std::string store_before = read_text(fixture.store);
  const fs::path out = fixture.dir.path() / "out.log", stats = fixture.dir.path() / "stats.json",
                 err = fixture.dir.path() / "err.txt";
  ASSERT_EQ(fixture.replay(fixture.input, out, "--stats 1", stats, err), 0) << read_text(err);

  const std::vector<LogRecord> inputs = read_log(fixture.input);
  const std::vector<LogRecord> outputs = read_log(out);
  std::vector<const LogRecord*> raw, angle;
  for (const auto& r : inputs)
    if (r.frame.id == kSensorRawId) raw.push_back(&r);
  for (const auto& r : outputs)
    if (r.frame.id == kAngleOutId) angle.push_back(&r);
  ASSERT_EQ(raw.size(), fixture.sensor_frames);
  ASSERT_EQ(angle.size(), raw.size()) << "exactly one ANGLE_OUT per SENSOR_RAW (faulty ones included)";
  for (std::size_t i = 0; i < raw.size(); ++i) {
    ASSERT_EQ(angle[i]->frame.timestamp_ns, raw[i]->frame.timestamp_ns) << "ANGLE_OUT " << i << " carries its input's time";
  }
  for (const auto& r : outputs) ASSERT_EQ(r.interface_name(), "vcan7");

  std::unique_ptr<test::GatewayHarness> holder;
  const test::GatewayHarness& reference = *reference_run(fixture, holder);
  ASSERT_EQ(outputs.size(), reference.outputs.size()) << "the same frames, cyclic ones and acks included";
  std::size_t acks = 0, cyclic = 0;
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    ASSERT_TRUE(same_payload(outputs[i].frame, reference.outputs[i])) << "output " << i << " (id 0x" << std::hex
                                                                      << outputs[i].frame.id << ")";
    ASSERT_EQ(outputs[i].frame.timestamp_ns, reference.outputs[i].timestamp_ns) << "output " << i;
    if (outputs[i].frame.id == 0x6C8) ++acks;
    if (outputs[i].frame.id == 0x300 || outputs[i].frame.id == 0x310) ++cyclic;
  }
  EXPECT_EQ(acks, 2u);
  EXPECT_GT(cyclic, 10u) << "GW_STATUS and CALIB_PARAMS fire on the log's clock";
  EXPECT_EQ(reference.crc_failures, 0);

  // The decoded angle is the sweep (the replay is not just self-consistent).
  std::size_t valid = 0;
  for (const auto& a : reference.angles[0]) valid += a.valid ? 1 : 0;
  EXPECT_GE(valid, fixture.sensor_frames - 40);

  // --stats: one JSON line with the counters of the run.
  const auto j = nlohmann::json::parse(read_text(stats), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << read_text(stats);
  const auto& sensor = j["sensors"][0];
  EXPECT_EQ(sensor["received"].get<std::size_t>(), fixture.sensor_frames);
  EXPECT_EQ(sensor["sent"].get<std::size_t>(), fixture.sensor_frames);
  EXPECT_EQ(sensor["rejected_crc"].get<std::uint64_t>(), fixture.bad_crc);
  EXPECT_EQ(sensor["rejected_repeated"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(sensor["commands"].get<std::uint64_t>(), 2u);
  EXPECT_EQ(read_text(fixture.store), store_before) << "a replay never writes the store";
}

TEST(Replay, MergeWritesTheInputsInTimeOrder) {
  Fixture fixture;
  const fs::path plain = fixture.dir.path() / "plain.log", merged = fixture.dir.path() / "merged.log",
                 ignored = fixture.dir.path() / "stdout.txt", err = fixture.dir.path() / "err.txt";
  ASSERT_EQ(fixture.replay(fixture.input, plain, "", ignored, err), 0) << read_text(err);
  ASSERT_EQ(fixture.replay(fixture.input, merged, "--merge", ignored, err), 0) << read_text(err);
  const auto inputs = read_log(fixture.input);
  const auto outputs = read_log(plain);
  const auto all = read_log(merged);
  ASSERT_EQ(all.size(), inputs.size() + outputs.size());
  std::vector<const LogRecord*> merged_inputs, merged_outputs;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (i > 0) {
      ASSERT_LE(all[i - 1].frame.timestamp_ns, all[i].frame.timestamp_ns) << "record " << i << " out of time order";
    }
    (all[i].interface_name() == "vcan0" ? merged_inputs : merged_outputs).push_back(&all[i]);
    if (all[i].frame.id == kAngleOutId) {
      ASSERT_GT(i, 0u);
      EXPECT_EQ(all[i - 1].frame.id, kSensorRawId) << "ANGLE_OUT " << i << " follows the frame that caused it";
      EXPECT_EQ(all[i - 1].frame.timestamp_ns, all[i].frame.timestamp_ns);
    }
  }
  ASSERT_EQ(merged_inputs.size(), inputs.size());
  ASSERT_EQ(merged_outputs.size(), outputs.size());
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    ASSERT_TRUE(same_payload(merged_inputs[i]->frame, inputs[i].frame)) << "input " << i;
    ASSERT_EQ(merged_inputs[i]->frame.timestamp_ns, inputs[i].frame.timestamp_ns) << "input " << i;
  }
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    ASSERT_TRUE(same_payload(merged_outputs[i]->frame, outputs[i].frame)) << "output " << i;
    ASSERT_EQ(merged_outputs[i]->interface_name(), "vcan7");
  }
}

// Three bad lines among the records and a comment line (not a candump record either).
fs::path damaged_log(const Fixture& fixture, std::size_t& valid_raw, std::vector<std::size_t>& bad_lines) {
  std::istringstream text(read_text(fixture.input));
  const fs::path damaged = fixture.dir.path() / "damaged.log";
  std::ofstream out_file(damaged);
  std::string line;
  std::size_t line_number = 0;
  valid_raw = 0;
  while (std::getline(text, line)) {
    ++line_number;
    out_file << line << '\n';
    if (line.find(" 0A0#") != std::string::npos) ++valid_raw;
    if (line_number == 10) {
      bad_lines.push_back(line_number + bad_lines.size() + 1);
      out_file << "# a comment line\n";
    }
    if (line_number == 100 || line_number == 1000 || line_number == 1500) {
      bad_lines.push_back(line_number + bad_lines.size() + 1);
      if (bad_lines.size() == 2) out_file << "(1700000000.100500) vcan0 0A0#ZZ112233\n";           // bad data
      if (bad_lines.size() == 3) out_file << "(1700000000.9) vcan0 0A0#0011223344556677\n";         // bad time
      if (bad_lines.size() == 4) out_file << "(1700000001.500100) vcan0 0A0#00112233445566778899\n";  // too long
    }
  }
  return damaged;
}

// The damaged log and where its replay writes.
struct DamagedReplay {
  Fixture fixture;
  std::size_t valid_raw = 0;
  std::vector<std::size_t> bad_lines;
  fs::path damaged = damaged_log(fixture, valid_raw, bad_lines);
  fs::path out = fixture.dir.path() / "out.log", stats = fixture.dir.path() / "stats.json",
           err = fixture.dir.path() / "err.txt";
};

TEST(Replay, AMalformedLineStopsTheReplayNamingFileLineAndColumn) {
  DamagedReplay d;
  auto& [fixture, valid_raw, bad_lines, damaged, out, stats, err] = d;
  EXPECT_EQ(fixture.replay(damaged, out, "", stats, err), 1) << "bad data: exit code 1\n" << read_text(err);
  const std::string errors = read_text(err);
  EXPECT_NE(errors.find("damaged.log:" + std::to_string(bad_lines[0]) + ":1: not a candump record"), std::string::npos)
      << errors;
}

TEST(Replay, SkipMalformedSkipsCountsAndReportsThem) {
  DamagedReplay d;
  auto& [fixture, valid_raw, bad_lines, damaged, out, stats, err] = d;
  EXPECT_EQ(fixture.replay(damaged, out, "--stats 1 --skip-malformed", stats, err), 0) << read_text(err);
  const std::string errors = read_text(err);
  EXPECT_NE(errors.find("4 malformed records skipped"), std::string::npos) << errors;
  for (std::size_t line : bad_lines)
    EXPECT_NE(errors.find("damaged.log:" + std::to_string(line) + ":"), std::string::npos) << "file:line of " << line << "\n" << errors;
  // The output is complete all the same: one ANGLE_OUT per valid SENSOR_RAW line.
  std::size_t angles = 0;
  for (const auto& r : read_log(out)) angles += r.frame.id == kAngleOutId ? 1 : 0;
  EXPECT_EQ(valid_raw, fixture.sensor_frames);
  EXPECT_EQ(angles, valid_raw);
  const auto j = nlohmann::json::parse(read_text(stats), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << read_text(stats);
  EXPECT_EQ(j["sensors"][0]["received"].get<std::size_t>(), valid_raw) << "malformed lines are never used";
}

TEST(Replay, FromStdinToStdoutGivesTheSameOutput) {
  Fixture fixture;
  const fs::path out = fixture.dir.path() / "out.log", piped = fixture.dir.path() / "piped.log",
                 ignored = fixture.dir.path() / "stdout.txt", err = fixture.dir.path() / "err.txt";
  ASSERT_EQ(fixture.replay(fixture.input, out, "", ignored, err), 0) << read_text(err);
  const std::string command = "cat " + fixture.input.string() + " | " + test::cli_path().string() +
                              " run --replay - --output - --iface-out vcan7 --calib " + fixture.store.string() +
                              " --command-key " + fixture.key.string() + " --log-level error > " + piped.string() + " 2> " + err.string();
  ASSERT_EQ(run_shell(command), 0) << read_text(err);
  EXPECT_EQ(read_text(piped), read_text(out));
}

// Two sensors in cyclic mode with the same input: one tick makes 2 × (ANGLE_OUT + GW_STATUS + 7
// CALIB_PARAMS pages while the online estimate changes) = 18 frames. Each sensor must publish the
// same frames as the other, and none may be lost (seen: sensor 2 published 5 of the 7 pages).
TEST(Replay, TwoCyclicSensorsWithTheSameInputPublishTheSameFrames) {
  test::TempDir dir;
  const fs::path input = dir / "two.log", output = dir / "out.log", stats = dir / "stats.json", err = dir / "err.txt";
  const fs::path config = dir / "gateway.toml";
  test::write_text(config, "[gateway]\ncalib = \"" + (dir / "calib.json").string() +
                               "\"\n[[sensor]]\nnumber = 1\nmode = \"cyclic\"\n[[sensor]]\nnumber = 2\nmode = \"cyclic\"\n");
  sim::SimulatorConfig one;  // uncalibrated sensors: the online estimate changes all the time
  one.seed = 62;
  one.duration_s = 3.0;
  one.motion.kind = sim::MotionKind::kConstantSpeed;
  one.motion.speed_deg_s = 180.0;
  sim::SimulatorConfig two = one;
  two.sensor = 2;
  std::printf("two cyclic sensors: simulator seed %llu\n", static_cast<unsigned long long>(one.seed));
  auto sim1 = test::make_simulator(one), sim2 = test::make_simulator(two);
  {
    auto writer = protocol::LogWriter::open(input.string());
    ASSERT_TRUE(writer);
    sim::SimFrame a, b;
    while (sim1.next(a) && sim2.next(b)) {  // the same times: sensor 1's frame, then sensor 2's
      ASSERT_TRUE(writer->write(a.frame, "vcan0"));
      ASSERT_TRUE(writer->write(b.frame, "vcan0"));
    }
    ASSERT_TRUE(writer->close());
  }
  const std::string command = test::cli_path().string() + " run --replay " + input.string() + " --output " +
                              output.string() + " --config " + config.string() + " --stats 1 > " + stats.string() +
                              " 2> " + err.string();
  ASSERT_EQ(run_shell(command), 0) << read_text(err);

  config::GatewayConfig unused;
  unused.calib_path = (dir / "unused.json").string();
  test::GatewayHarness decoder(unused, false);
  std::map<protocol::MessageSlot, std::array<std::vector<double>, 2>> pages;  // page numbers per sensor
  std::map<protocol::MessageSlot, std::array<std::size_t, 2>> counts;
  const std::array<protocol::MessageSlot, 3> slots{protocol::MessageSlot::kAngleOut, protocol::MessageSlot::kGwStatus,
                                                   protocol::MessageSlot::kCalibParams};
  for (const auto& record : read_log(output)) {
    for (int sensor = 1; sensor <= 2; ++sensor) {
      const auto& roles = decoder.roles(sensor);
      for (const auto slot : slots) {
        if (record.frame.id != roles.message(slot)->id) continue;
        const auto s = static_cast<std::size_t>(sensor - 1);
        ++counts[slot][s];
        if (slot == protocol::MessageSlot::kCalibParams) {
          pages[slot][s].push_back(roles.read(protocol::Role::kCalibPage, record.frame.payload()).value_or(-1));
        }
      }
    }
  }
  for (const auto slot : slots) {
    EXPECT_GT(counts[slot][0], 0u) << protocol::to_string(slot);
    EXPECT_EQ(counts[slot][0], counts[slot][1]) << protocol::to_string(slot) << ": sensor 1 vs sensor 2";
  }
  EXPECT_EQ(pages[protocol::MessageSlot::kCalibParams][0], pages[protocol::MessageSlot::kCalibParams][1])
      << "the same CALIB_PARAMS pages in the same order";
  const auto j = nlohmann::json::parse(read_text(stats), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << read_text(stats);
  for (const auto& sensor : j["sensors"]) EXPECT_EQ(sensor["dropped"].get<std::uint64_t>(), 0u) << sensor.dump();
}

// The fixture's log with its timestamps changed by `shift(line number, time)`.
template <typename Shift>
fs::path retimed_log(const Fixture& fixture, const std::string& name, Shift shift) {
  const fs::path path = fixture.dir.path() / name;
  auto writer = protocol::LogWriter::open(path.string());
  EXPECT_TRUE(writer);
  std::size_t line = 0;
  for (LogRecord record : read_log(fixture.input)) {
    record.frame.timestamp_ns = shift(++line, record.frame.timestamp_ns);
    EXPECT_TRUE(writer->write(record));
  }
  EXPECT_TRUE(writer->close());
  return path;
}

// Seen: a one-day jump in a 3-line log wrote 1,728,003 cyclic frames; a line dated years ahead
// wrote 15.8 GB. After a jump the cyclic frames resume as live after a pause: one, then the cycle.
TEST(Replay, AForwardJumpResumesTheCyclicFramesInsteadOfFillingTheGap) {
  Fixture fixture;
  constexpr std::int64_t kHourNs = 3'600'000'000'000;
  const fs::path plain = fixture.dir.path() / "plain.log", jumped_out = fixture.dir.path() / "jumped_out.log",
                 ignored = fixture.dir.path() / "stdout.txt", err = fixture.dir.path() / "err.txt";
  ASSERT_EQ(fixture.replay(fixture.input, plain, "", ignored, err), 0) << read_text(err);
  const fs::path jumped =
      retimed_log(fixture, "jumped.log", [](std::size_t line, std::int64_t t) { return line > 100 ? t + kHourNs : t; });
  ASSERT_EQ(fixture.replay(jumped, jumped_out, "", ignored, err), 0) << read_text(err);
  const std::string errors = read_text(err);
  EXPECT_NE(errors.find("jumped.log:101: time jumps forward 3600.0"), std::string::npos) << "the jump is reported\n"
                                                                                         << errors;
  const auto before = read_log(plain), after = read_log(jumped_out);
  // The same active time: at most one extra frame per cyclic stream and CALIB_PARAMS page.
  EXPECT_LE(after.size(), before.size() + 9) << "output bounded by the input and the log's active time";
  EXPECT_GE(after.size() + 9, before.size());
  std::size_t angles = 0;
  for (const auto& r : after) angles += r.frame.id == kAngleOutId ? 1 : 0;
  EXPECT_EQ(angles, fixture.sensor_frames);
  for (std::size_t i = 1; i < after.size(); ++i)
    ASSERT_LE(after[i - 1].frame.timestamp_ns, after[i].frame.timestamp_ns) << "output " << i << " out of time order";
}

// A record dated before the previous one is counted, reported with its line, and processed at the
// previous time: the pipeline's clocks never go back (so neither do the output's).
TEST(Replay, ATimestampGoingBackIsReportedWithItsLineAndNeverMovesTheClockBack) {
  Fixture fixture;
  const fs::path out = fixture.dir.path() / "out.log", ignored = fixture.dir.path() / "stdout.txt",
                 err = fixture.dir.path() / "err.txt";
  const fs::path back = retimed_log(fixture, "back.log", [](std::size_t line, std::int64_t t) {
    return line == 200 || line == 300 ? t - 500'000'000 : t;
  });
  ASSERT_EQ(fixture.replay(back, out, "", ignored, err), 0) << read_text(err);
  const std::string errors = read_text(err);
  EXPECT_NE(errors.find("back.log:200: time goes back 0.49"), std::string::npos) << errors;
  EXPECT_NE(errors.find("back.log:300: time goes back 0.49"), std::string::npos) << errors;
  EXPECT_NE(errors.find("2 records dated before the previous one"), std::string::npos) << errors;
  const auto outputs = read_log(out);
  for (std::size_t i = 1; i < outputs.size(); ++i)
    ASSERT_LE(outputs[i - 1].frame.timestamp_ns, outputs[i].frame.timestamp_ns) << "output " << i << " goes back";
}

TEST(Replay, MissingInputIsAnIoError) {
  test::TempDir dir;
  const std::string command = test::cli_path().string() + " run --replay " + (dir.path() / "none.log").string() +
                              " --output " + (dir.path() / "out.log").string() + " --calib " +
                              (dir.path() / "calib.json").string() + " 2> /dev/null";
  EXPECT_EQ(run_shell(command), 3);
}

}  // namespace
}  // namespace anglegw::gateway
