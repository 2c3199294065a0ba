// Issue 13 item 2, as seen: a stranger's SET_ZERO moved the zero, a captured CALIB_CMD replayed
// later was accepted, CLEAR_ZERO and RESET_ONLINE were accepted while the shaft turned at 400 °/s,
// and SAVE wrote the store synchronously on the frame path. Real Gateway, shipped DBC, real stores.

#include <gtest/gtest.h>

#include <cstdio>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

using test::GatewayHarness;
using test::make_simulator;

constexpr int kSetZero = static_cast<int>(Command::kSetZero);
constexpr int kClearZero = static_cast<int>(Command::kClearZero);
constexpr int kResetOnline = static_cast<int>(Command::kResetOnline);
constexpr int kSave = static_cast<int>(Command::kSave);
constexpr int kDone = static_cast<int>(CommandResult::kDone);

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
  explicit Bench(const sim::SimulatorConfig& sim_config)
      : simulator(make_simulator(sim_config)),
        stored(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})).has_value()),
        harness(config()) {}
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

}  // namespace
}  // namespace anglegw::gateway
