// Issue 13 item 2, as seen: a stranger's SET_ZERO moved the zero, a captured CALIB_CMD replayed
// later was accepted, CLEAR_ZERO and RESET_ONLINE were accepted while the shaft turned at 400 °/s,
// and SAVE wrote the store synchronously on the frame path. Real Gateway, shipped DBC, real stores.

#include <gtest/gtest.h>

#include <cstdio>

#include <sys/stat.h>
#include <unistd.h>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/command_key.hpp"
#include "anglegw/gateway/freshness_file.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

using test::GatewayHarness;
using test::make_simulator;

using test::kClearZero;
using test::kDone;
using test::kResetOnline;
using test::kSave;
using test::kSetZero;

sim::SimulatorConfig motion(sim::MotionKind kind, double start_deg, double speed_deg_s, double duration_s,
                            std::uint64_t seed) {
  sim::SimulatorConfig config;
  config.seed = seed;
  config.duration_s = duration_s;
  config.motion.kind = kind;
  config.motion.start_deg = start_deg;
  config.motion.speed_deg_s = speed_deg_s;
  std::printf("simulator seed %llu\n", static_cast<unsigned long long>(seed));
  return config;
}

struct Bench {
  explicit Bench(const sim::SimulatorConfig& sim_config, bool with_key = true)
      : simulator(make_simulator(sim_config)),
        stored(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})).has_value()),
        harness(config(), true, with_key) {}
  config::GatewayConfig config() const {
    config::GatewayConfig c;
    c.calib_path = (dir.path() / "calib.json").string();
    return c;
  }
  // Runs the simulation up to `until_s`.
  void run_until(double until_s) {
    sim::SimFrame frame;
    while (static_cast<double>(last_ns - first_ns) * 1e-9 < until_s && simulator.next(frame)) {
      if (first_ns == 0) first_ns = frame.frame.timestamp_ns;
      last_ns = frame.frame.timestamp_ns;
      harness.feed(frame.frame, frame.angle_deg);
    }
  }
  test::TempDir dir;
  sim::Simulator simulator;
  bool stored;
  GatewayHarness harness;
  std::int64_t first_ns = 0, last_ns = 0;
};

TEST(CommandAuth, AStrangersSetZeroChangesNothing) {
  // The stranger knows the DBC (CRC-8H2F, DataID, counter) but not the key.
  Bench bench(motion(sim::MotionKind::kStandstill, 37.0, 0.0, 1.0, 41));
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  bench.run_until(0.5);
  bench.harness.feed(bench.harness.command(1, kSetZero, 1, bench.last_ns + 100'000, false, /*authenticate=*/false));
  bench.run_until(1.0);
  ASSERT_EQ(bench.harness.acks[0].size(), 1u);
  EXPECT_EQ(bench.harness.acks[0][0].result, static_cast<int>(CommandResult::kRefusedAuth));
  EXPECT_EQ(bench.harness.gateway().pipelines()[0].counters().commands_refused_auth, 1u);
  EXPECT_EQ(bench.harness.gateway().pipelines()[0].persist_state().zero_offset_deg, 0.0);
  EXPECT_NEAR(bench.harness.angles[0].back().angle_deg, 37.0, 0.1);
}

TEST(CommandAuth, ACapturedCommandReplayedLaterIsRefused) {
  Bench bench(motion(sim::MotionKind::kStandstill, 37.0, 0.0, 3.0, 42));
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  GatewayHarness& h = bench.harness;
  bench.run_until(0.5);
  const protocol::Frame captured = h.command(1, kSetZero, 1, bench.last_ns + 100'000);
  h.feed(captured);
  bench.run_until(1.7);
  h.feed(h.command(1, kClearZero, 2, bench.last_ns + 100'000));
  bench.run_until(2.9);
  protocol::Frame replayed = captured;
  replayed.timestamp_ns = bench.last_ns + 100'000;
  h.feed(replayed);
  bench.run_until(3.0);
  ASSERT_EQ(h.acks[0].size(), 3u);
  EXPECT_EQ(h.acks[0][0].result, kDone);
  EXPECT_EQ(h.acks[0][1].result, kDone);
  EXPECT_EQ(h.acks[0][2].result, static_cast<int>(CommandResult::kRefusedAuth)) << "the replayed SET_ZERO";
  EXPECT_EQ(h.acks[0][2].freshness, 2) << "the ack teaches the last accepted freshness";
  EXPECT_EQ(h.gateway().pipelines()[0].persist_state().zero_offset_deg, 0.0);
}

TEST(CommandAuth, ClearZeroAndResetOnlineAreRefusedAt400DegPerSecond) {
  Bench bench(motion(sim::MotionKind::kConstantSpeed, 0.0, 400.0, 1.5, 43));
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  GatewayHarness& h = bench.harness;
  bench.run_until(0.5);
  h.feed(h.command(1, kClearZero, 1, bench.last_ns + 100'000));
  bench.run_until(1.0);
  h.feed(h.command(1, kResetOnline, 2, bench.last_ns + 100'000));
  bench.run_until(1.5);
  ASSERT_EQ(h.acks[0].size(), 2u);
  EXPECT_EQ(h.acks[0][0].result, static_cast<int>(CommandResult::kRefusedRateTooHigh));
  EXPECT_EQ(h.acks[0][1].result, static_cast<int>(CommandResult::kRefusedRateTooHigh));
}

TEST(CommandAuth, SaveIsNotWrittenOnTheFrameThread) {
  // The SAVE's frame is processed without a store write: its ack comes once the writer thread
  // has written, never out of the process() call that received it.
  Bench bench(motion(sim::MotionKind::kStandstill, -63.0, 0.0, 1.0, 44));
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  GatewayHarness& h = bench.harness;
  bench.run_until(0.5);
  OutputBuffer out;
  h.gateway().process(h.command(1, kSave, 9, bench.last_ns + 100'000), out);
  const auto* ack = h.roles(1).message(protocol::MessageSlot::kCalibAck);
  for (std::size_t i = 0; i < out.count; ++i) {
    EXPECT_NE(out.frames[i].id, ack->id) << "SAVE acknowledged from the frame path: the write was synchronous";
  }
  out.clear();
  // The writer thread writes the freshness, then the store; then the ack says DONE.
  h.gateway().wait_for_commands();
  h.gateway().answer_commands(bench.last_ns + 200'000, out);
  ASSERT_EQ(out.count, 1u);
  EXPECT_EQ(out.frames[0].id, ack->id);
  EXPECT_EQ(h.roles(1).read(protocol::Role::kAckResult, out.frames[0].payload()).value_or(-1), kDone);
  EXPECT_EQ(h.gateway().store_writes_off_writer_thread(), 1u) << "only the start record";
  EXPECT_EQ(test::read_text(bench.dir.path() / "calib.json.freshness"), "1\n");
  auto stored = calib::load_calibration(bench.dir.path() / "calib.json");
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_NEAR(stored->calibration.angle_deg, -63.0, 0.1);
}

TEST(CommandAuth, ANopTeachesTheFreshnessAndNeedsNoMac) {
  Bench bench(motion(sim::MotionKind::kStandstill, 12.0, 0.0, 2.0, 45));
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  GatewayHarness& h = bench.harness;
  bench.run_until(0.3);
  h.feed(h.command(1, 0, 1, bench.last_ns + 100'000, false, /*authenticate=*/false));
  h.feed(h.command(1, kSetZero, 2, bench.last_ns + 200'000));
  bench.run_until(1.5);
  h.feed(h.command(1, 0, 3, bench.last_ns + 100'000, false, false));
  ASSERT_EQ(h.acks[0].size(), 3u);
  EXPECT_EQ(h.acks[0][0].result, kDone);
  EXPECT_EQ(h.acks[0][0].freshness, 0) << "a new gateway: nothing accepted yet";
  EXPECT_EQ(h.acks[0][1].result, kDone);
  EXPECT_EQ(h.acks[0][1].freshness, 1);
  EXPECT_EQ(h.acks[0][2].freshness, 1) << "NOP changes nothing";
  EXPECT_EQ(load_freshness(bench.dir.path() / "calib.json.freshness").value_or(99), 1u);
}

TEST(CommandAuth, WithoutAKeyEveryStateChangingCommandIsRefused) {
  Bench bench(motion(sim::MotionKind::kStandstill, 12.0, 0.0, 1.0, 46), /*with_key=*/false);
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  GatewayHarness& h = bench.harness;
  bench.run_until(0.3);
  for (int command : {kSetZero, kClearZero, kResetOnline, kSave, 0}) {
    h.feed(h.command(1, command, command, bench.last_ns + 100'000 * (command + 1)));
  }
  ASSERT_EQ(h.acks[0].size(), 5u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(h.acks[0][i].result, static_cast<int>(CommandResult::kRefusedNoKey));
  EXPECT_EQ(h.acks[0][4].result, kDone) << "NOP";
  EXPECT_EQ(h.gateway().pipelines()[0].persist_state().zero_offset_deg, 0.0);
}

TEST(CommandAuth, DisabledCommandsAreRefusedEvenWithAValidMac) {
  test::TempDir dir;
  auto simulator = make_simulator(motion(sim::MotionKind::kStandstill, 12.0, 0.0, 1.0, 47));
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  config.sensors[0].commands_enabled = false;
  GatewayHarness h(config);
  ASSERT_TRUE(h.ok());
  sim::SimFrame frame;
  while (simulator.next(frame)) h.feed(frame.frame, frame.angle_deg);
  for (int command : {0, kSetZero, kSave}) h.feed(h.command(1, command, command, frame.frame.timestamp_ns + 1000 * (command + 1)));
  ASSERT_EQ(h.acks[0].size(), 3u);
  for (const auto& ack : h.acks[0]) EXPECT_EQ(ack.result, static_cast<int>(CommandResult::kRefusedDisabled));
}

TEST(CommandAuth, TheFreshnessSurvivesARestartSoAnOldFrameStaysRefused) {
  test::TempDir dir;
  auto simulator = make_simulator(motion(sim::MotionKind::kStandstill, 30.0, 0.0, 1.0, 48));
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  const auto key = test::write_key_file(dir.path() / "command.key");
  config.command_key_file = key.string();
  protocol::Frame captured;
  {
    GatewayHarness h(config);
    ASSERT_TRUE(h.ok());
    sim::SimFrame frame;
    while (simulator.next(frame)) h.feed(frame.frame, frame.angle_deg);
    captured = h.command(1, kClearZero, 5, frame.frame.timestamp_ns + 1000);
    h.feed(captured);
    ASSERT_EQ(h.acks[0].size(), 1u);
    EXPECT_EQ(h.acks[0][0].result, kDone);
  }
  auto again = make_simulator(motion(sim::MotionKind::kStandstill, 30.0, 0.0, 0.5, 49));
  GatewayHarness h(config);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h.gateway().pipelines()[0].command_freshness(), 1u) << "read from calib.json.freshness";
  sim::SimFrame frame;
  while (again.next(frame)) h.feed(frame.frame, frame.angle_deg);
  captured.timestamp_ns = frame.frame.timestamp_ns + 1000;
  h.feed(captured);
  ASSERT_EQ(h.acks[0].size(), 1u);
  EXPECT_EQ(h.acks[0][0].result, static_cast<int>(CommandResult::kRefusedAuth));
}

TEST(CommandAuth, ACommandInFlightDuringAReloadIsAnsweredAfterIt) {
  Bench bench(motion(sim::MotionKind::kStandstill, 25.0, 0.0, 1.0, 50));
  ASSERT_TRUE(bench.stored && bench.harness.ok());
  GatewayHarness& h = bench.harness;
  bench.run_until(0.5);
  OutputBuffer out;
  h.gateway().process(h.command(1, kSetZero, 4, bench.last_ns + 100'000), out);
  ASSERT_TRUE(h.gateway().commands_in_flight());
  ASSERT_TRUE(h.gateway().reload(h.keyed(bench.config())));
  out.clear();
  h.gateway().answer_commands(bench.last_ns + 200'000, out);
  EXPECT_FALSE(h.gateway().commands_in_flight());
  const auto* ack = h.roles(1).message(protocol::MessageSlot::kCalibAck);
  ASSERT_GE(out.count, 1u);
  EXPECT_EQ(out.frames[0].id, ack->id);
  EXPECT_EQ(h.roles(1).read(protocol::Role::kAckResult, out.frames[0].payload()).value_or(-1), kDone);
  EXPECT_NEAR(h.gateway().pipelines()[0].persist_state().zero_offset_deg, 25.0, 0.1) << "SET_ZERO took effect";
}

TEST(CommandKey, ModeOwnerAndContentAreChecked) {
  test::TempDir dir;
  const auto good = test::write_key_file(dir.path() / "good.key");
  ASSERT_TRUE(load_command_key(good)) << "0600";
  EXPECT_TRUE(load_command_key(test::write_key_file(dir.path() / "group.key", test::kTestKeyHex, 0640))) << "0640";
  const struct {
    const char* name;
    mode_t mode;
    const char* why;
  } unsafe[] = {{"world-readable.key", 0644, "world-readable"},
                {"group-writable.key", 0660, "group-writable"},
                {"world-writable.key", 0602, "world-writable"}};
  for (const auto& c : unsafe) {
    const auto loaded = load_command_key(test::write_key_file(dir.path() / c.name, test::kTestKeyHex, c.mode));
    ASSERT_FALSE(loaded) << c.name;
    EXPECT_EQ(loaded.error().kind, ErrorKind::kBadData);
    EXPECT_NE(loaded.error().message.find(c.why), std::string::npos) << loaded.error().message;
  }
  const auto short_key = load_command_key(test::write_key_file(dir.path() / "short.key", "2b7e1516zz"));
  ASSERT_FALSE(short_key);
  EXPECT_NE(short_key.error().message.find("short.key:1:9: expected the 128-bit key"), std::string::npos)
      << short_key.error().message;
  EXPECT_FALSE(load_command_key(test::write_key_file(dir.path() / "two.key", std::string(test::kTestKeyHex) + "\nmore")));
  if (::geteuid() == 0) {  // CI runs as root: a key owned by another user is refused
    const auto foreign = test::write_key_file(dir.path() / "foreign.key");
    ASSERT_EQ(::chown(foreign.c_str(), 12345, 12345), 0);
    const auto loaded = load_command_key(foreign);
    ASSERT_FALSE(loaded);
    EXPECT_NE(loaded.error().message.find("owned by uid 12345"), std::string::npos) << loaded.error().message;
  }
  const auto missing = load_command_key(dir.path() / "missing.key");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().kind, ErrorKind::kIo);
  const auto directory = load_command_key(dir.path());
  ASSERT_FALSE(directory);
  EXPECT_EQ(directory.error().kind, ErrorKind::kBadData);
  // The gateway refuses to start on an unsafe key.
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  config.command_key_file = (dir.path() / "world-readable.key").string();
  auto gateway = Gateway::create(config, [](const std::string&, bool) {});
  ASSERT_FALSE(gateway);
  EXPECT_NE(gateway.error().message.find("world-readable"), std::string::npos) << gateway.error().message;
}

TEST(CommandKey, AMalformedFreshnessFileRefusesTheStart) {
  test::TempDir dir;
  test::write_text(dir.path() / "calib.json.freshness", "12x\n");
  const auto loaded = load_freshness(dir.path() / "calib.json.freshness");
  ASSERT_FALSE(loaded);
  EXPECT_NE(loaded.error().message.find("calib.json.freshness:1:3:"), std::string::npos) << loaded.error().message;
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  EXPECT_FALSE(Gateway::create(config, [](const std::string&, bool) {}));
  test::write_text(dir.path() / "calib.json.freshness", "16777216\n");
  EXPECT_FALSE(load_freshness(dir.path() / "calib.json.freshness")) << "beyond 24 bits";
  EXPECT_EQ(load_freshness(dir.path() / "none.freshness").value_or(99), 0u) << "no file: a new gateway";
}

}  // namespace
}  // namespace anglegw::gateway
