// Multi-turn state across restarts and input gaps, in process: gateway A sweeps the wheel over
// more than two turns and stops cleanly; gateway B starts from the same calibration store with
// restore_turn_after_clean_stop. The stored turn is used only when the new angle lies within ±90°
// of the stored one; otherwise TURN_UNKNOWN = 1 and ANGLE_VALID = 0 until SET_ZERO (or the reset
// policy). Without the option, and after any unclean stop (turn_kill_loop_test.cpp), the turn is
// never restored. A wrong turn is never published as valid.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

using test::GatewayHarness;
using test::make_simulator;

constexpr std::int64_t kEpochA = 1'700'000'000'000'000'000;
constexpr std::int64_t kEpochB = 1'700'000'100'000'000'000;  // 100 s later
constexpr double kSweepEndDeg = 2.3 * 360.0;                // 828°: turn 2, 108° into it

config::GatewayConfig config_in(const test::TempDir& dir) {
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  config.sensors[0].restore_turn_after_clean_stop = true;
  return config;
}

std::filesystem::path store_of(const test::TempDir& dir) { return dir.path() / "calib.json"; }

// A quarter of a sine sweep: from 0° to +2.3 turns in 2 s, ending at rest (peak 650 °/s).
sim::SimulatorConfig sweep_to_end(std::uint64_t seed) {
  sim::SimulatorConfig config;
  config.seed = seed;
  config.epoch_ns = kEpochA;
  config.duration_s = 2.0;
  config.motion.kind = sim::MotionKind::kSineSweep;
  config.motion.sweep_turns = 2.3;
  config.motion.sweep_period_s = 8.0;
  std::printf("sweep seed %llu\n", static_cast<unsigned long long>(seed));
  return config;
}

sim::SimulatorConfig rest_at(double angle_deg, std::int64_t epoch_ns, double duration_s, std::uint64_t seed) {
  sim::SimulatorConfig config;
  config.seed = seed;
  config.epoch_ns = epoch_ns;
  config.duration_s = duration_s;
  config.motion.kind = sim::MotionKind::kStandstill;
  config.motion.start_deg = angle_deg;
  std::printf("rest at %.1f°, seed %llu\n", angle_deg, static_cast<unsigned long long>(seed));
  return config;
}

// Gateway A: an EOL store with the sensor's truth, the sweep, then a graceful shutdown.
// Returns the last published angle.
double run_gateway_a(const test::TempDir& dir, bool flush = true) {
  auto simulator = make_simulator(sweep_to_end(41));
  EXPECT_TRUE(calib::save_calibration(store_of(dir), test::truth_calibration(simulator, {25.0})));
  GatewayHarness a(config_in(dir));
  EXPECT_TRUE(a.ok());
  a.run(simulator);
  EXPECT_FALSE(a.angles[0].empty());
  if (a.angles[0].empty()) return std::nan("");
  const auto& last = a.angles[0].back();
  EXPECT_TRUE(last.valid);
  EXPECT_NEAR(last.angle_deg, kSweepEndDeg, 0.1) << "A followed the sweep over the turns";
  if (flush) a.gateway().flush_stores();
  return last.angle_deg;
}

TEST(Restart, WithoutTheOptionACleanStopRestoresNoTurn) {
  test::TempDir dir;
  run_gateway_a(dir);
  auto stored = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_TRUE(stored->calibration.clean_stop);
  auto simulator = make_simulator(rest_at(kSweepEndDeg, kEpochB, 0.3, 48));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].restore_turn_after_clean_stop = false;
  GatewayHarness b(config);
  ASSERT_TRUE(b.ok());
  b.run(simulator);
  ASSERT_EQ(b.angles[0].size(), 300u);
  for (const auto& a : b.angles[0]) {
    ASSERT_TRUE(a.turn_unknown);
    ASSERT_FALSE(a.valid);
  }
}

TEST(Restart, TheStartRecordSaysNoCleanStopUntilTheStop) {
  test::TempDir dir;
  run_gateway_a(dir);
  GatewayHarness b(config_in(dir));
  ASSERT_TRUE(b.ok());
  b.gateway().start();  // as the live loop does once its sockets are open
  auto running = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(running) << running.error().message;
  EXPECT_FALSE(running->calibration.clean_stop) << "written before B's first frame: kill -9 now restores nothing";
  EXPECT_TRUE(running->calibration.has_turn_state);
  EXPECT_EQ(running->calibration.eol.size(), 1u);
  b.gateway().flush_stores();
  auto stopped = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(stopped) << stopped.error().message;
  EXPECT_TRUE(stopped->calibration.clean_stop) << "B stopped before any frame: A's turn is still good";
  EXPECT_EQ(stopped->calibration.turn_count, 2);
}

TEST(Restart, StoreHoldsTheTurnStateAfterShutdown) {
  test::TempDir dir;
  const double last = run_gateway_a(dir);
  auto stored = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_TRUE(stored->calibration.has_turn_state);
  EXPECT_EQ(stored->calibration.turn_count, 2);
  EXPECT_NEAR(stored->calibration.angle_deg, last, 0.01) << "flushed: the very last angle";
  EXPECT_EQ(stored->calibration.eol.size(), 1u) << "the EOL set survives the gateway's writes";
}

class RestartContinues : public ::testing::TestWithParam<double> {};

TEST_P(RestartContinues, WithinSixtyDegreesOfTheStoredAngle) {
  const double delta = GetParam();
  test::TempDir dir;
  run_gateway_a(dir);
  auto simulator = make_simulator(rest_at(kSweepEndDeg + delta, kEpochB, 0.5, 42));
  GatewayHarness b(config_in(dir));
  ASSERT_TRUE(b.ok());
  b.run(simulator);
  const auto& out = b.angles[0];
  ASSERT_EQ(out.size(), 500u);
  for (std::size_t i = 0; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].valid) << "frame " << i;
    ASSERT_FALSE(out[i].turn_unknown) << "frame " << i;
    ASSERT_NEAR(out[i].angle_deg, kSweepEndDeg + delta, 0.1) << "frame " << i << ": the multi-turn angle goes on";
  }
  EXPECT_EQ(b.gateway().pipelines()[0].persist_state().turn_count, delta > 72.0 ? 3 : 2);
}

INSTANTIATE_TEST_SUITE_P(Deltas, RestartContinues, ::testing::Values(0.0, 55.0, -58.0, 60.0, -60.0, 85.0),
                         [](const ::testing::TestParamInfo<double>& param_info) {
                           const double d = param_info.param;
                           return std::string(d < 0 ? "minus" : "plus") + std::to_string(static_cast<int>(std::fabs(d)));
                         });

class RestartTurnUnknown : public ::testing::TestWithParam<double> {};

TEST_P(RestartTurnUnknown, FarFromTheStoredAngleUntilSetZero) {
  const double delta = GetParam();
  test::TempDir dir;
  run_gateway_a(dir);
  auto simulator = make_simulator(rest_at(kSweepEndDeg + delta, kEpochB, 1.0, 43));
  GatewayHarness b(config_in(dir));
  ASSERT_TRUE(b.ok());
  sim::SimFrame sim;
  std::size_t before_zero = 0;
  while (simulator.next(sim)) {
    b.feed(sim.frame, sim.angle_deg);
    if (before_zero == 0 && sim.time_ns >= 600'000'000) {
      before_zero = b.angles[0].size();
      b.feed(b.command(1, static_cast<int>(Command::kSetZero), 9, sim.frame.timestamp_ns + 100'000));
    }
  }
  const auto& out = b.angles[0];
  ASSERT_EQ(out.size(), 1000u);
  ASSERT_GT(before_zero, 500u);
  for (std::size_t i = 0; i < before_zero; ++i) {
    ASSERT_TRUE(out[i].turn_unknown) << "frame " << i;
    ASSERT_FALSE(out[i].valid) << "frame " << i << ": a wrong turn is never valid";
  }
  ASSERT_EQ(b.acks[0].size(), 1u);
  EXPECT_EQ(b.acks[0][0].result, static_cast<int>(CommandResult::kDone)) << "SET_ZERO settles an unknown turn";
  for (std::size_t i = before_zero; i < out.size(); ++i) {
    ASSERT_FALSE(out[i].turn_unknown) << "frame " << i;
    ASSERT_TRUE(out[i].valid) << "frame " << i;
    ASSERT_NEAR(out[i].angle_deg, 0.0, 0.1) << "frame " << i;
  }
  // The settled state is what the store holds next.
  b.gateway().flush_stores();
  auto stored = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_FALSE(b.gateway().pipelines()[0].turn_unknown());
  EXPECT_NEAR(stored->calibration.angle_deg - stored->calibration.zero_offset_deg, 0.0, 0.1);
}

INSTANTIATE_TEST_SUITE_P(Deltas, RestartTurnUnknown, ::testing::Values(150.0, -150.0, 95.0, 180.0),
                         [](const ::testing::TestParamInfo<double>& param_info) {
                           const double d = param_info.param;
                           return std::string(d < 0 ? "minus" : "plus") + std::to_string(static_cast<int>(std::fabs(d)));
                         });

// After gateway A, gateway B under the reset policy with the wheel at rest 150° past A's last
// angle (978°: too far, the turn is unknown), for 0.5 s.
std::unique_ptr<GatewayHarness> restart_far_under_reset_policy(const test::TempDir& dir, std::uint64_t seed,
                                                               config::OutputMode mode = config::OutputMode::kEvent) {
  run_gateway_a(dir);
  auto simulator = make_simulator(rest_at(kSweepEndDeg + 150.0, kEpochB, 0.5, seed));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].turn_unknown_policy = config::TurnUnknownPolicy::kReset;
  config.sensors[0].mode = mode;
  auto b = std::make_unique<GatewayHarness>(config);
  if (b->ok()) b->run(simulator);
  return b;
}

TEST(Restart, ResetPolicyStartsAgainAtTurnZero) {
  test::TempDir dir;
  const auto harness = restart_far_under_reset_policy(dir, 44);
  GatewayHarness& b = *harness;
  ASSERT_TRUE(b.ok());
  const auto& out = b.angles[0];
  ASSERT_EQ(out.size(), 500u);
  // As on a first start: turn 0, the angle in (−180°, 180°]: 978° − 3 × 360° = −102°. Frame 0 is
  // the one that flags the re-base (ResetPolicyPublishesOneTurnUnknownFrameBeforeTheSettledAngle).
  for (std::size_t i = 1; i < out.size(); ++i) {
    ASSERT_FALSE(out[i].turn_unknown) << "frame " << i;
    ASSERT_TRUE(out[i].valid) << "frame " << i;
    ASSERT_NEAR(out[i].angle_deg, -102.0, 0.1) << "frame " << i;
  }
  EXPECT_EQ(b.gateway().pipelines()[0].persist_state().turn_count, 0);
  b.gateway().flush_stores();
  auto stored = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_EQ(stored->calibration.turn_count, 0);
  EXPECT_NEAR(stored->calibration.angle_deg, -102.0, 0.1);
}

// The number of ANGLE_OUT frames with TURN_UNKNOWN = 1, and the index of the first valid one.
struct TurnUnknownFrames {
  std::size_t count = 0;
  std::size_t first_index = 0;
  std::size_t first_valid_index = 0;
};
TurnUnknownFrames turn_unknown_frames(const std::vector<test::AngleOut>& out) {
  TurnUnknownFrames frames;
  frames.first_index = out.size();
  frames.first_valid_index = out.size();
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i].turn_unknown) {
      if (frames.count++ == 0) frames.first_index = i;
    }
    if (out[i].valid && frames.first_valid_index == out.size()) frames.first_valid_index = i;
  }
  return frames;
}

TEST(Restart, ResetPolicyPublishesOneTurnUnknownFrameBeforeTheSettledAngle) {
  test::TempDir dir;
  const auto harness = restart_far_under_reset_policy(dir, 53);
  const GatewayHarness& b = *harness;
  ASSERT_TRUE(b.ok());
  const auto& out = b.angles[0];
  ASSERT_EQ(out.size(), 500u);
  // Exactly one frame tells consumers the turn was reset, and it comes before any valid angle.
  const TurnUnknownFrames flagged = turn_unknown_frames(out);
  EXPECT_EQ(flagged.count, 1u);
  ASSERT_EQ(flagged.first_index, 0u) << "the frame of the re-base";
  EXPECT_FALSE(out[0].valid) << "TURN_UNKNOWN = 1 is never valid";
  EXPECT_EQ(out[0].rate_deg_s, 0.0);
  EXPECT_EQ(flagged.first_valid_index, 1u) << "the settled angle is valid from the next frame";
  for (std::size_t i = 1; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].valid) << "frame " << i;
    ASSERT_NEAR(out[i].angle_deg, -102.0, 0.1) << "frame " << i;
  }
  EXPECT_EQ(b.crc_failures, 0);
  EXPECT_EQ(b.counter_failures, 0);
}

TEST(Restart, ResetPolicyFlagsTheResetOnceInCyclicModeToo) {
  // In cyclic mode the flag waits for the next cyclic ANGLE_OUT, however many inputs come first.
  test::TempDir dir;
  const auto harness = restart_far_under_reset_policy(dir, 54, config::OutputMode::kCyclic);
  const GatewayHarness& b = *harness;
  ASSERT_TRUE(b.ok());
  const auto& out = b.angles[0];
  ASSERT_GE(out.size(), 45u) << "10 ms cycle over 0.5 s";
  const TurnUnknownFrames flagged = turn_unknown_frames(out);
  EXPECT_EQ(flagged.count, 1u);
  ASSERT_LT(flagged.first_index, out.size());
  EXPECT_FALSE(out[flagged.first_index].valid);
  EXPECT_GT(flagged.first_valid_index, flagged.first_index) << "no valid angle before the reset is flagged";
  for (std::size_t i = flagged.first_index + 1; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].valid) << "frame " << i;
    ASSERT_NEAR(out[i].angle_deg, -102.0, 0.1) << "frame " << i;
  }
}

TEST(Restart, SetZeroWhileTurningFastWithTheTurnUnknownIsRefused) {
  // ANGLE_RATE is 0 while the turn is unknown; the guard must see the shaft turning all the same.
  test::TempDir dir;
  run_gateway_a(dir);
  sim::SimulatorConfig turning = rest_at(kSweepEndDeg + 150.0, kEpochB, 1.0, 55);  // turn unknown
  turning.motion.kind = sim::MotionKind::kConstantSpeed;
  turning.motion.speed_deg_s = 90.0;  // far above the 5 °/s guard
  auto simulator = make_simulator(turning);
  GatewayHarness b(config_in(dir));
  ASSERT_TRUE(b.ok());
  sim::SimFrame sim;
  bool sent = false;
  while (simulator.next(sim)) {
    b.feed(sim.frame, sim.angle_deg);
    if (!sent && sim.time_ns >= 500'000'000) {
      b.feed(b.command(1, static_cast<int>(Command::kSetZero), 11, sim.frame.timestamp_ns + 100'000));
      sent = true;
    }
  }
  ASSERT_EQ(b.acks[0].size(), 1u);
  EXPECT_EQ(b.acks[0][0].result, static_cast<int>(CommandResult::kRefusedRateTooHigh));
  const auto& out = b.angles[0];
  ASSERT_EQ(out.size(), 1000u);
  for (std::size_t i = 0; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].turn_unknown) << "frame " << i << ": the refused SET_ZERO settled nothing";
    ASSERT_FALSE(out[i].valid) << "frame " << i;
    ASSERT_EQ(out[i].rate_deg_s, 0.0) << "frame " << i;
  }
  EXPECT_TRUE(b.gateway().pipelines()[0].turn_unknown());
  EXPECT_EQ(b.gateway().pipelines()[0].persist_state().zero_offset_deg, 0.0);
}

TEST(Restart, ShutdownWithoutExplicitFlushStillContinues) {
  // The destruction of gateway A is a clean stop too: it writes the clean-stop record.
  test::TempDir dir;
  run_gateway_a(dir, /*flush=*/false);
  auto stored = calib::load_calibration(store_of(dir));
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_EQ(stored->calibration.turn_count, 2);
  EXPECT_TRUE(stored->calibration.clean_stop);
  EXPECT_NEAR(stored->calibration.angle_deg, kSweepEndDeg, 0.1);
  auto simulator = make_simulator(rest_at(kSweepEndDeg, kEpochB, 0.3, 45));
  GatewayHarness b(config_in(dir));
  ASSERT_TRUE(b.ok());
  b.run(simulator);
  ASSERT_FALSE(b.angles[0].empty());
  for (const auto& a : b.angles[0]) {
    ASSERT_TRUE(a.valid);
    ASSERT_NEAR(a.angle_deg, kSweepEndDeg, 0.1);
  }
}

TEST(Restart, ZeroOffsetSurvivesTheRestart) {
  test::TempDir dir;
  {
    auto simulator = make_simulator(rest_at(200.0, kEpochA, 0.6, 46));
    ASSERT_TRUE(calib::save_calibration(store_of(dir), test::truth_calibration(simulator, {25.0})));
    GatewayHarness a(config_in(dir));
    ASSERT_TRUE(a.ok());
    sim::SimFrame sim;
    bool sent = false;
    while (simulator.next(sim)) {
      a.feed(sim.frame, sim.angle_deg);
      if (!sent && sim.time_ns >= 300'000'000) {
        a.feed(a.command(1, static_cast<int>(Command::kSetZero), 1, sim.frame.timestamp_ns + 100'000));
        sent = true;
      }
    }
    ASSERT_EQ(a.acks[0].size(), 1u);
    ASSERT_EQ(a.acks[0][0].result, static_cast<int>(CommandResult::kDone));
    EXPECT_NEAR(a.angles[0].back().angle_deg, 0.0, 0.1);
    a.gateway().flush_stores();
  }
  // 200° is −160° on turn 0; +30° crosses into turn 1 — the same continuous angle: ANGLE = +30°.
  auto simulator = make_simulator(rest_at(230.0, kEpochB, 0.3, 47));
  GatewayHarness b(config_in(dir));
  ASSERT_TRUE(b.ok());
  b.run(simulator);
  ASSERT_FALSE(b.angles[0].empty());
  for (const auto& a : b.angles[0]) {
    ASSERT_TRUE(a.valid);
    ASSERT_NEAR(a.angle_deg, 30.0, 0.1);
  }
}

TEST(Restart, FirstStartWithoutTurnStateTakesTheAngleInTurnZero) {
  test::TempDir dir;
  auto simulator = make_simulator(rest_at(kSweepEndDeg, kEpochA, 0.2, 48));
  // An EOL store written by a bench, without any gateway turn state.
  ASSERT_TRUE(calib::save_calibration(store_of(dir), test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  ASSERT_FALSE(harness.angles[0].empty());
  for (const auto& a : harness.angles[0]) {
    ASSERT_TRUE(a.valid);
    ASSERT_FALSE(a.turn_unknown);
    ASSERT_NEAR(a.angle_deg, kSweepEndDeg - 720.0, 0.1);  // 108°
  }
}

// ---------------------------------------------------------------------------------------------
// Input gaps: longer than 180° / max rate (90 ms at 2000 °/s), the continuity is re-checked.

struct GapRun {
  std::vector<test::AngleOut> before, after;
  bool unknown_at_end = false;
  std::vector<GatewayHarness::Ack> acks;
  std::size_t after_set_zero = 0;  // index in `after` of the first frame after the SET_ZERO
};

// Turns at 360 °/s for 1.47 s (to about 529°, turn 1), then `gap_s` without input, then the
// wheel at rest `moved_deg` further. `policy` for the sensor; SET_ZERO `set_zero_after_s` into the
// rest when given.
GapRun run_gap(double gap_s, double moved_deg, config::TurnUnknownPolicy policy = config::TurnUnknownPolicy::kHold,
               std::optional<double> set_zero_after_s = std::nullopt) {
  test::TempDir dir;
  sim::SimulatorConfig first;
  first.seed = 51;
  first.epoch_ns = kEpochA;
  first.duration_s = 1.47;
  first.motion.kind = sim::MotionKind::kConstantSpeed;
  first.motion.speed_deg_s = 360.0;
  auto sim1 = make_simulator(first);
  EXPECT_TRUE(calib::save_calibration(store_of(dir), test::truth_calibration(sim1, {25.0})));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].turn_unknown_policy = policy;
  GatewayHarness harness(config);
  EXPECT_TRUE(harness.ok());
  sim::SimFrame sim;
  double last_truth = 0;
  std::int64_t last_ns = 0;
  while (sim1.next(sim)) {
    harness.feed(sim.frame, sim.angle_deg);
    last_truth = sim.angle_deg;
    last_ns = sim.frame.timestamp_ns;
  }
  GapRun run;
  run.before = harness.angles[0];
  const auto gap_ns = static_cast<std::int64_t>(std::llround(gap_s * 1e6)) * 1000;
  auto sim2 = make_simulator(rest_at(last_truth + moved_deg, last_ns + gap_ns, 0.5, 52));
  std::size_t set_zero_at = 0;
  while (sim2.next(sim)) {
    harness.feed(sim.frame, sim.angle_deg);
    if (set_zero_after_s && set_zero_at == 0 && static_cast<double>(sim.time_ns) * 1e-9 >= *set_zero_after_s) {
      harness.feed(harness.command(1, static_cast<int>(Command::kSetZero), 12, sim.frame.timestamp_ns + 100'000));
      set_zero_at = harness.angles[0].size();
    }
  }
  run.acks = harness.acks[0];
  run.after_set_zero = set_zero_at - std::min(set_zero_at, run.before.size());
  run.after.assign(harness.angles[0].begin() + static_cast<std::ptrdiff_t>(run.before.size()), harness.angles[0].end());
  run.unknown_at_end = harness.gateway().pipelines()[0].turn_unknown();
  std::printf("gap %.3f s, moved %.1f° from %.3f°\n", gap_s, moved_deg, last_truth);
  return run;
}

TEST(InputGap, LongGapWithTheWheelMovedFarSetsTurnUnknown) {
  const GapRun run = run_gap(0.3, 120.0);
  ASSERT_FALSE(run.before.empty());
  EXPECT_TRUE(run.before.back().valid);
  EXPECT_GT(run.before.back().angle_deg, 500.0) << "turn 1 before the gap";
  ASSERT_EQ(run.after.size(), 500u);
  for (std::size_t i = 0; i < run.after.size(); ++i) {
    ASSERT_TRUE(run.after[i].turn_unknown) << "frame " << i << " after the gap";
    ASSERT_FALSE(run.after[i].valid) << "frame " << i << " after the gap";
  }
  EXPECT_TRUE(run.unknown_at_end);
}

// 300 ms at max_rate 2000 °/s: the shaft may have turned 600°, so a 60° step may be −300° or
// +420°: the turn is unknown however little it seems to have moved (it was kept before).
TEST(InputGap, LongGapThatCanHideATurnIsUnknownEvenWhenTheWheelSeemsToHaveMovedLittle) {
  const GapRun run = run_gap(0.3, 60.0);
  ASSERT_EQ(run.after.size(), 500u);
  EXPECT_TRUE(run.after.front().turn_unknown);
  for (const auto& a : run.after) ASSERT_FALSE(a.valid);
  EXPECT_TRUE(run.unknown_at_end);
}

// 120 ms: the shaft may have turned 240° (< 270°), so a step within ±90° is the motion itself.
TEST(InputGap, LongGapWithTheWheelMovedLittleContinues) {
  const GapRun run = run_gap(0.12, 60.0);
  ASSERT_EQ(run.after.size(), 500u);
  for (std::size_t i = 0; i < run.after.size(); ++i) {
    ASSERT_FALSE(run.after[i].turn_unknown) << "frame " << i;
    ASSERT_TRUE(run.after[i].valid) << "frame " << i;
    ASSERT_NEAR(run.after[i].angle_deg, run.after[i].truth_deg, 0.1) << "frame " << i << ": same turn kept";
  }
}

TEST(InputGap, GapJustOverTheLimitIsCheckedToo) {
  // 100 ms > 90 ms: a 120° move is plausible for the step check (1200 °/s) but the gap is long.
  const GapRun run = run_gap(0.1, 120.0);
  ASSERT_EQ(run.after.size(), 500u);
  EXPECT_TRUE(run.after.front().turn_unknown);
  EXPECT_FALSE(run.after.front().valid);
  EXPECT_TRUE(run.unknown_at_end);
}

TEST(InputGap, ShortGapKeepsTheTurn) {
  // 50 ms < 90 ms: a 60° move (1200 °/s) passes the step check and the turn is simply followed.
  const GapRun run = run_gap(0.05, 60.0);
  ASSERT_EQ(run.after.size(), 500u);
  for (std::size_t i = 0; i < run.after.size(); ++i) {
    ASSERT_FALSE(run.after[i].turn_unknown) << "frame " << i;
    ASSERT_TRUE(run.after[i].valid) << "frame " << i;
    ASSERT_NEAR(run.after[i].angle_deg, run.after[i].truth_deg, 0.1) << "frame " << i;
  }
}

TEST(InputGap, ResetPolicyAfterALongGap) {
  const GapRun run = run_gap(0.3, 120.0, config::TurnUnknownPolicy::kReset);
  ASSERT_EQ(run.after.size(), 500u);
  EXPECT_FALSE(run.unknown_at_end);
  // The re-base is flagged on its frame, once.
  EXPECT_TRUE(run.after[0].turn_unknown);
  EXPECT_FALSE(run.after[0].valid);
  EXPECT_EQ(turn_unknown_frames(run.after).count, 1u);
  const double expected = wrap_angle_deg(run.after.back().truth_deg);  // turn 0 again
  for (std::size_t i = 1; i < run.after.size(); ++i) {
    ASSERT_TRUE(run.after[i].valid) << "frame " << i;
    ASSERT_NEAR(run.after[i].angle_deg, expected, 0.1) << "frame " << i;
  }
}

TEST(InputGap, SetZeroAtRestSettlesTheTurnLostAtSpeed) {
  // Before the gap the wheel turned at 360 °/s; at rest after it, with the turn unknown, the rate
  // guard must judge the rest, not the last rate from before the gap.
  const GapRun run = run_gap(0.3, 120.0, config::TurnUnknownPolicy::kHold, 0.3);
  ASSERT_EQ(run.after.size(), 500u);
  ASSERT_EQ(run.acks.size(), 1u);
  EXPECT_EQ(run.acks[0].result, static_cast<int>(CommandResult::kDone));
  ASSERT_GT(run.after_set_zero, 250u);
  for (std::size_t i = 0; i < run.after_set_zero; ++i) {
    ASSERT_TRUE(run.after[i].turn_unknown) << "frame " << i;
    ASSERT_FALSE(run.after[i].valid) << "frame " << i;
  }
  for (std::size_t i = run.after_set_zero; i < run.after.size(); ++i) {
    ASSERT_FALSE(run.after[i].turn_unknown) << "frame " << i;
    ASSERT_TRUE(run.after[i].valid) << "frame " << i;
    ASSERT_NEAR(run.after[i].angle_deg, 0.0, 0.1) << "frame " << i;
  }
  EXPECT_FALSE(run.unknown_at_end);
}

}  // namespace
}  // namespace anglegw::gateway
