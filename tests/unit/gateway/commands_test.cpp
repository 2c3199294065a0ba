// CALIB_CMD in process: simulator frames and tester commands through a real Gateway (shipped DBC,
// real store in a temporary folder); CALIB_ACK, ANGLE_OUT and CALIB_PARAMS decoded with the codec.
// Each command is acknowledged with the sequence echoed; its guards refuse it with the DBC's reason.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

using protocol::Role;
using test::GatewayHarness;
using test::make_simulator;

using test::kClearZero;
using test::kDone;
using test::kResetOnline;
using test::kSave;
using test::kSetZero;

config::GatewayConfig config_in(const test::TempDir& dir) {
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  return config;
}

// A gateway on a fresh store that holds the simulator's truth at 25 °C, as after an EOL run.
struct CalibratedGateway {
  explicit CalibratedGateway(sim::Simulator sim)
      : simulator(std::move(sim)),
        stored(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})).has_value()),
        harness(config_in(dir)) {}
  [[nodiscard]] bool ready() const { return stored && harness.ok(); }

  test::TempDir dir;
  sim::Simulator simulator;
  bool stored;
  GatewayHarness harness;
};

sim::SimulatorConfig at_rest(double angle_deg, double duration_s, std::uint64_t seed) {
  sim::SimulatorConfig config;
  config.seed = seed;
  config.duration_s = duration_s;
  config.motion.kind = sim::MotionKind::kStandstill;
  config.motion.start_deg = angle_deg;
  std::printf("simulator seed %llu\n", static_cast<unsigned long long>(seed));
  return config;
}

sim::SimulatorConfig turning(double speed_deg_s, double duration_s, std::uint64_t seed) {
  sim::SimulatorConfig config = at_rest(0.0, duration_s, seed);
  config.motion.kind = sim::MotionKind::kConstantSpeed;
  config.motion.start_deg = 10.0;
  config.motion.speed_deg_s = speed_deg_s;
  return config;
}

// A scripted command: sent 100 µs after the first sensor frame at or after `at_s`.
struct Scripted {
  double at_s;
  int command;
  int sequence;
  bool corrupt_crc = false;
};

// Runs the simulation through the harness with the commands interleaved. Returns, per command,
// the index in harness.angles[0] of the first ANGLE_OUT after it and of harness.outputs after its ack.
struct Marks {
  std::vector<std::size_t> angle_index;
  std::vector<std::size_t> output_index;
};

Marks run_with_commands(GatewayHarness& harness, sim::Simulator& simulator, const std::vector<Scripted>& script) {
  Marks marks;
  std::size_t next = 0;
  sim::SimFrame sim;
  while (simulator.next(sim)) {
    harness.feed(sim.frame, sim.angle_deg, sim.faulty);
    while (next < script.size() && static_cast<double>(sim.time_ns) * 1e-9 >= script[next].at_s) {
      const Scripted& s = script[next];
      marks.output_index.push_back(harness.outputs.size());
      harness.feed(harness.command(1, s.command, s.sequence, sim.frame.timestamp_ns + 100'000, s.corrupt_crc));
      marks.angle_index.push_back(harness.angles[0].size());
      ++next;
    }
  }
  EXPECT_EQ(next, script.size()) << "every scripted command was sent";
  return marks;
}

// The value of a CALIB_PARAMS page among harness.outputs[from..], or nullopt.
std::optional<double> params_page(const GatewayHarness& harness, std::size_t from, int page, Role role) {
  const auto& roles = harness.roles(1);
  const auto* params = roles.message(protocol::MessageSlot::kCalibParams);
  for (std::size_t i = from; i < harness.outputs.size(); ++i) {
    const auto& frame = harness.outputs[i];
    if (frame.id != params->id) continue;
    if (roles.read(Role::kCalibPage, frame.payload()).value_or(-1) != page) continue;
    return roles.read(role, frame.payload());
  }
  return std::nullopt;
}

// The value of the last CALIB_PARAMS page before harness.outputs[before], or nullopt.
std::optional<double> params_page_before(const GatewayHarness& harness, std::size_t before, int page, Role role) {
  const auto& roles = harness.roles(1);
  const auto* params = roles.message(protocol::MessageSlot::kCalibParams);
  for (std::size_t i = std::min(before, harness.outputs.size()); i-- > 0;) {
    const auto& frame = harness.outputs[i];
    if (frame.id != params->id) continue;
    if (roles.read(Role::kCalibPage, frame.payload()).value_or(-1) != page) continue;
    return roles.read(role, frame.payload());
  }
  return std::nullopt;
}

double mean_angle(const std::vector<test::AngleOut>& out, std::size_t from, std::size_t to) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = from; i < std::min(to, out.size()); ++i) {
    sum += out[i].angle_deg;
    ++n;
  }
  return n == 0 ? std::nan("") : sum / static_cast<double>(n);
}

TEST(Commands, SetZeroAtRestIsDoneAndZeroesTheAngle) {
  CalibratedGateway run(make_simulator(at_rest(37.0, 1.0, 21)));
  ASSERT_TRUE(run.ready());
  sim::Simulator& simulator = run.simulator;
  GatewayHarness& harness = run.harness;
  const Marks marks = run_with_commands(harness, simulator, {{0.5, kSetZero, 42}});
  ASSERT_EQ(harness.acks[0].size(), 1u);
  EXPECT_EQ(harness.acks[0][0].command, kSetZero);
  EXPECT_EQ(harness.acks[0][0].sequence, 42) << "the sequence is echoed";
  EXPECT_EQ(harness.acks[0][0].result, kDone);
  const auto& out = harness.angles[0];
  const std::size_t split = marks.angle_index[0];
  ASSERT_GT(split, 400u);
  ASSERT_GT(out.size(), split + 400);
  EXPECT_NEAR(mean_angle(out, 100, split), 37.0, 0.05);
  for (std::size_t i = split; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].valid) << "frame " << i;
    ASSERT_NEAR(out[i].angle_deg, 0.0, 0.1) << "frame " << i << " after SET_ZERO";
  }
  // The new zero is announced in CALIB_PARAMS at once and goes to the store (urgent).
  const auto zero = params_page(harness, marks.output_index[0], 5, Role::kZeroOffset);
  ASSERT_TRUE(zero.has_value());
  EXPECT_NEAR(*zero, 37.0, 0.1);
  EXPECT_NEAR(harness.gateway().pipelines()[0].persist_state().zero_offset_deg, 37.0, 0.1);
  harness.gateway().flush_stores();
  auto stored = calib::load_calibration(run.dir.path() / "calib.json");
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_NEAR(stored->calibration.zero_offset_deg, 37.0, 0.1);
  EXPECT_EQ(harness.crc_failures, 0);
  EXPECT_EQ(harness.counter_failures, 0);
}

TEST(Commands, SetZeroWhileTurningIsRefusedAndChangesNothing) {
  CalibratedGateway run(make_simulator(turning(30.0, 1.5, 22)));  // 30 °/s: above the 5 °/s guard
  ASSERT_TRUE(run.ready());
  sim::Simulator& simulator = run.simulator;
  GatewayHarness& harness = run.harness;
  const Marks marks = run_with_commands(harness, simulator, {{0.7, kSetZero, 7}});
  ASSERT_EQ(harness.acks[0].size(), 1u);
  EXPECT_EQ(harness.acks[0][0].command, kSetZero);
  EXPECT_EQ(harness.acks[0][0].sequence, 7);
  EXPECT_EQ(harness.acks[0][0].result, static_cast<int>(CommandResult::kRefusedRateTooHigh));
  // The angle goes on against the truth, without a zero; nothing to persist.
  const auto after = test::error_stats(harness.angles[0], marks.angle_index[0], harness.angles[0].size());
  EXPECT_GT(after.count, 700u);
  EXPECT_LT(after.peak, 0.12);
  const auto& pipeline = harness.gateway().pipelines()[0];
  EXPECT_EQ(pipeline.persist_state().zero_offset_deg, 0.0);
  EXPECT_EQ(pipeline.counters().commands_refused, 1u);
  const auto zero = params_page(harness, marks.output_index[0], 5, Role::kZeroOffset);
  if (zero) {
    EXPECT_EQ(*zero, 0.0);
  }
}

TEST(Commands, SetZeroBelowTheRateGuardIsDone) {
  CalibratedGateway run(make_simulator(turning(2.0, 1.0, 23)));  // 2 °/s: creeping, below 5 °/s
  ASSERT_TRUE(run.ready());
  sim::Simulator& simulator = run.simulator;
  GatewayHarness& harness = run.harness;
  const Marks marks = run_with_commands(harness, simulator, {{0.5, kSetZero, 8}});
  ASSERT_EQ(harness.acks[0].size(), 1u);
  EXPECT_EQ(harness.acks[0][0].result, kDone);
  // From then on ANGLE counts from the zero: 2 °/s × the time since.
  const auto& out = harness.angles[0];
  const auto& last = out.back();
  const double since_s = static_cast<double>(last.timestamp_ns - out[marks.angle_index[0]].timestamp_ns) * 1e-9;
  EXPECT_NEAR(last.angle_deg, 2.0 * since_s, 0.1);
}

TEST(Commands, CommandWithABadCrcIsRefusedE2e) {
  CalibratedGateway run(make_simulator(at_rest(-120.0, 1.0, 24)));
  ASSERT_TRUE(run.ready());
  sim::Simulator& simulator = run.simulator;
  GatewayHarness& harness = run.harness;
  const Marks marks = run_with_commands(harness, simulator, {{0.4, kSetZero, 1, true}, {0.7, kSetZero, 2}});
  ASSERT_EQ(harness.acks[0].size(), 2u);
  EXPECT_EQ(harness.acks[0][0].sequence, 1);
  EXPECT_EQ(harness.acks[0][0].result, static_cast<int>(CommandResult::kRefusedE2e));
  const auto& out = harness.angles[0];
  EXPECT_NEAR(mean_angle(out, marks.angle_index[0], marks.angle_index[1]), -120.0, 0.05)
      << "the corrupted SET_ZERO changed nothing";
  // The next correctly sealed command is accepted again.
  EXPECT_EQ(harness.acks[0][1].sequence, 2);
  EXPECT_EQ(harness.acks[0][1].result, kDone);
  EXPECT_NEAR(mean_angle(out, marks.angle_index[1], out.size()), 0.0, 0.05);
  const auto& counters = harness.gateway().pipelines()[0].counters();
  EXPECT_EQ(counters.command_e2e.crc_error, 1u);
  EXPECT_EQ(counters.commands, 2u);
  EXPECT_EQ(counters.commands_refused, 1u);
}

TEST(Commands, ACommandReplayedAfterAReloadIsRefusedAsRepeated) {
  // SIGHUP keeps the command E2E history (the protection did not change): a frame captured before
  // the reload and sent again after it is a repeat, not a fresh start.
  CalibratedGateway run(make_simulator(at_rest(40.0, 0.5, 25)));
  ASSERT_TRUE(run.ready());
  sim::Simulator& simulator = run.simulator;
  GatewayHarness& harness = run.harness;
  harness.run(simulator);
  const std::int64_t t = harness.outputs.back().timestamp_ns;
  protocol::Frame command = harness.command(1, kClearZero, 7, t + 1000);
  harness.feed(command);
  ASSERT_TRUE(harness.gateway().reload(harness.keyed(config_in(run.dir))));
  command.timestamp_ns = t + 2000;
  harness.feed(command);
  ASSERT_EQ(harness.acks[0].size(), 2u);
  EXPECT_EQ(harness.acks[0][0].result, kDone);
  EXPECT_EQ(harness.acks[0][1].result, static_cast<int>(CommandResult::kRefusedE2e));
  EXPECT_EQ(harness.gateway().pipelines()[0].counters().command_e2e.repeated, 1u);
}

TEST(Commands, DisabledCommandsAreRefused) {
  test::TempDir dir;
  auto simulator = make_simulator(at_rest(80.0, 1.0, 25));
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].commands_enabled = false;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  run_with_commands(harness, simulator, {{0.3, kSetZero, 10}, {0.5, kResetOnline, 11}, {0.7, kSave, 12}});
  ASSERT_EQ(harness.acks[0].size(), 3u) << "refused commands are still acknowledged";
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(harness.acks[0][i].sequence, static_cast<int>(10 + i));
    EXPECT_EQ(harness.acks[0][i].result, static_cast<int>(CommandResult::kRefusedDisabled));
  }
  EXPECT_EQ(harness.acks[0][0].command, kSetZero);
  EXPECT_EQ(harness.acks[0][1].command, kResetOnline);
  EXPECT_EQ(harness.acks[0][2].command, kSave);
  const auto& out = harness.angles[0];
  EXPECT_NEAR(mean_angle(out, out.size() - 200, out.size()), 80.0, 0.05);
  EXPECT_EQ(harness.gateway().pipelines()[0].persist_state().zero_offset_deg, 0.0);
}

TEST(Commands, ClearZeroRestoresTheAngle) {
  // CLEAR_ZERO more than a second after SET_ZERO: accepted commands are budgeted to one a second.
  CalibratedGateway run(make_simulator(at_rest(37.0, 2.0, 26)));
  ASSERT_TRUE(run.ready());
  sim::Simulator& simulator = run.simulator;
  GatewayHarness& harness = run.harness;
  const Marks marks = run_with_commands(harness, simulator, {{0.4, kSetZero, 3}, {1.5, kClearZero, 4}});
  ASSERT_EQ(harness.acks[0].size(), 2u);
  EXPECT_EQ(harness.acks[0][0].result, kDone);
  EXPECT_EQ(harness.acks[0][1].command, kClearZero);
  EXPECT_EQ(harness.acks[0][1].sequence, 4);
  EXPECT_EQ(harness.acks[0][1].result, kDone);
  const auto& out = harness.angles[0];
  EXPECT_NEAR(mean_angle(out, marks.angle_index[0], marks.angle_index[1]), 0.0, 0.05);
  for (std::size_t i = marks.angle_index[1]; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].valid);
    ASSERT_NEAR(out[i].angle_deg, out[i].truth_deg, 0.1) << "frame " << i << " after CLEAR_ZERO";
  }
  const auto zero = params_page(harness, marks.output_index[1], 5, Role::kZeroOffset);
  ASSERT_TRUE(zero.has_value());
  EXPECT_EQ(*zero, 0.0);
  harness.gateway().flush_stores();
  auto stored = calib::load_calibration(run.dir.path() / "calib.json");
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_EQ(stored->calibration.zero_offset_deg, 0.0);
}

TEST(Commands, ResetOnlineReturnsToTheEolSet) {
  test::TempDir dir;
  // The EOL set is the sensor's truth except for 3 % offsets and a 4 % amplitude error: the online
  // estimate moves away from it while the sensor turns (180 °/s, 3 turns before the reset).
  sim::SimulatorConfig sim_config = turning(180.0, 8.0, 27);
  auto simulator = make_simulator(sim_config);
  calib::SensorCalibration eol = test::truth_calibration(simulator, {25.0});
  eol.eol[0].params.offset_x += 300.0;
  eol.eol[0].params.offset_y -= 300.0;
  eol.eol[0].params.amplitude_y *= 1.04;
  const calib::SensorParams eol_params = eol.eol[0].params;
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol));
  // The rate guard (set_zero_max_rate_deg_s, 5 °/s by default) would refuse RESET_ONLINE while
  // the shaft turns; this bench accepts it at 180 °/s (the guard itself: CommandAuth tests).
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].set_zero_max_rate_deg_s = 1000.0;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  const Marks marks = run_with_commands(harness, simulator, {{6.0, kResetOnline, 99}});
  ASSERT_EQ(harness.acks[0].size(), 1u);
  EXPECT_EQ(harness.acks[0][0].command, kResetOnline);
  EXPECT_EQ(harness.acks[0][0].sequence, 99);
  EXPECT_EQ(harness.acks[0][0].result, kDone);
  const auto& out = harness.angles[0];
  const std::size_t split = marks.angle_index[0];
  ASSERT_GT(split, 0u);
  ASSERT_LT(split, out.size());
  EXPECT_TRUE(out[split - 1].online_active) << "online adaptation was running before the reset";
  EXPECT_FALSE(out[split].online_active) << "ONLINE_ACTIVE = 0 right after RESET_ONLINE";
  EXPECT_TRUE(out[split].calibrated) << "still calibrated: the EOL set";
  // Before the reset CALIB_PARAMS showed the online estimate, right after it the EOL set again.
  const auto online_offset_x = params_page_before(harness, marks.output_index[0], 0, Role::kOffsetX);
  const auto offset_x = params_page(harness, marks.output_index[0], 0, Role::kOffsetX);
  const auto offset_y = params_page(harness, marks.output_index[0], 1, Role::kOffsetY);
  const auto amplitude_y = params_page(harness, marks.output_index[0], 3, Role::kAmplitudeY);
  const auto source = params_page(harness, marks.output_index[0], 0, Role::kParamsCalibSource);
  ASSERT_TRUE(offset_x && offset_y && amplitude_y && source);
  EXPECT_NEAR(*offset_x, eol_params.offset_x, 0.5);
  EXPECT_NEAR(*offset_y, eol_params.offset_y, 0.5);
  EXPECT_NEAR(*amplitude_y, eol_params.amplitude_y, 0.5);
  EXPECT_EQ(*source, static_cast<double>(static_cast<int>(CalibSource::kEol)));
  ASSERT_TRUE(online_offset_x.has_value());
  EXPECT_GT(std::fabs(*online_offset_x - eol_params.offset_x), 100.0) << "the online estimate had moved";
  const auto& pipeline = harness.gateway().pipelines()[0];
  EXPECT_GT(pipeline.counters().online_updates, 0u);
  harness.gateway().flush_stores();
  auto stored = calib::load_calibration(dir.path() / "calib.json");
  ASSERT_TRUE(stored) << stored.error().message;
  ASSERT_EQ(stored->calibration.eol.size(), 1u);
  EXPECT_EQ(stored->calibration.eol[0].params.offset_x, eol_params.offset_x) << "the EOL set is kept";
}

TEST(Commands, ResetOnlineClearsTheStoredOnlineState) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config = turning(180.0, 5.0, 28);
  auto simulator = make_simulator(sim_config);
  calib::SensorCalibration eol = test::truth_calibration(simulator, {25.0});
  eol.eol[0].params.offset_x += 300.0;
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol));
  config::GatewayConfig config = config_in(dir);
  {
    GatewayHarness harness(config);
    ASSERT_TRUE(harness.ok());
    harness.run(simulator);
    ASSERT_TRUE(harness.angles[0].back().online_active);
    harness.gateway().flush_stores();
  }
  auto adapted = calib::load_calibration(dir.path() / "calib.json");
  ASSERT_TRUE(adapted) << adapted.error().message;
  ASSERT_TRUE(adapted->calibration.online.valid) << "the online estimate was persisted";
  // Restart: the persisted estimate is in use; RESET_ONLINE at rest drops it at once.
  auto rest = make_simulator(at_rest(100.0, 0.6, 29));
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  const Marks marks = run_with_commands(harness, rest, {{0.3, kResetOnline, 5}});
  ASSERT_EQ(harness.acks[0].size(), 1u);
  EXPECT_EQ(harness.acks[0][0].result, kDone);
  const auto& out = harness.angles[0];
  EXPECT_TRUE(out[marks.angle_index[0] - 1].online_active) << "the stored online state was restored";
  for (std::size_t i = marks.angle_index[0]; i < out.size(); ++i) ASSERT_FALSE(out[i].online_active);
  harness.gateway().flush_stores();
  auto stored = calib::load_calibration(dir.path() / "calib.json");
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_FALSE(stored->calibration.online.valid);
  EXPECT_EQ(stored->calibration.eol[0].params.offset_x, eol.eol[0].params.offset_x);
}

TEST(Commands, SaveWritesTheZeroToTheStoreBeforeTheAck) {
  test::TempDir dir;
  auto simulator = make_simulator(at_rest(-63.0, 2.0, 30));
  const calib::SensorCalibration eol = test::truth_calibration(simulator, {25.0});
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  // Feed up to the SAVE, then look at the file right after its ack, before any flush.
  // SET_ZERO's own write takes the second's budget (docs/configuration.md, "Store write budget"):
  // a SAVE right after it is REFUSED_BUSY; one a second later is done.
  sim::SimFrame sim;
  bool zeroed = false, saved = false;
  while (simulator.next(sim)) {
    harness.feed(sim.frame, sim.angle_deg);
    if (!zeroed && sim.time_ns >= 500'000'000) {
      harness.feed(harness.command(1, kSetZero, 20, sim.frame.timestamp_ns + 100'000));
      harness.feed(harness.command(1, kSave, 21, sim.frame.timestamp_ns + 200'000));
      zeroed = true;
      ASSERT_EQ(harness.acks[0].size(), 2u);
      EXPECT_EQ(harness.acks[0][0].result, kDone);
      EXPECT_EQ(harness.acks[0][1].result, static_cast<int>(CommandResult::kRefusedBusy));
    }
    if (zeroed && !saved && sim.time_ns >= 1'600'000'000) {
      harness.feed(harness.command(1, kSave, 22, sim.frame.timestamp_ns + 100'000));
      saved = true;
      ASSERT_EQ(harness.acks[0].size(), 3u);
      EXPECT_EQ(harness.acks[0][2].command, kSave);
      EXPECT_EQ(harness.acks[0][2].sequence, 22);
      ASSERT_EQ(harness.acks[0][2].result, kDone);
      auto stored = calib::load_calibration(dir.path() / "calib.json");
      ASSERT_TRUE(stored) << stored.error().message;
      const auto& pipeline = harness.gateway().pipelines()[0];
      EXPECT_EQ(stored->calibration.zero_offset_deg, pipeline.persist_state().zero_offset_deg);
      EXPECT_NEAR(stored->calibration.zero_offset_deg, -63.0, 0.1);
      EXPECT_TRUE(stored->calibration.has_turn_state);
      EXPECT_EQ(stored->calibration.turn_count, 0);
      EXPECT_NEAR(stored->calibration.angle_deg, -63.0, 0.1);
      ASSERT_EQ(stored->calibration.eol.size(), 1u);
      EXPECT_EQ(stored->calibration.eol[0].params.amplitude_x, eol.eol[0].params.amplitude_x);
    }
  }
  ASSERT_TRUE(saved);
}

TEST(Commands, SaveWithoutAStoreFails) {
  test::TempDir dir;
  auto simulator = make_simulator(at_rest(10.0, 0.5, 31));
  GatewayHarness harness(config_in(dir), /*persist=*/false);  // replay-like: never writes
  ASSERT_TRUE(harness.ok());
  run_with_commands(harness, simulator, {{0.2, kSave, 77}});
  ASSERT_EQ(harness.acks[0].size(), 1u);
  EXPECT_EQ(harness.acks[0][0].result, static_cast<int>(CommandResult::kFailedStore));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "calib.json"));
}

TEST(Commands, SetZeroWithoutAValidAngleAndUnknownCommandsAreRefused) {
  test::TempDir dir;
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.feed(harness.command(1, kSetZero, 50, 1'700'000'000'000'000'000));
  harness.feed(harness.command(1, 200, 51, 1'700'000'000'001'000'000));
  ASSERT_EQ(harness.acks[0].size(), 2u);
  EXPECT_EQ(harness.acks[0][0].result, static_cast<int>(CommandResult::kRefusedNoValidAngle));
  EXPECT_EQ(harness.acks[0][1].command, 200);
  EXPECT_EQ(harness.acks[0][1].sequence, 51);
  EXPECT_EQ(harness.acks[0][1].result, static_cast<int>(CommandResult::kRefusedUnknownCommand));
  EXPECT_TRUE(harness.angles[0].empty()) << "commands produce no ANGLE_OUT";
}

TEST(Commands, CommandsForSensorTwoDoNotTouchSensorOne) {
  test::TempDir dir;
  config::GatewayConfig config = config_in(dir);
  config.sensors = {config::SensorConfig{}, config::SensorConfig{}};
  config.sensors[1].number = 2;
  sim::SimulatorConfig one = at_rest(45.0, 1.0, 32), two = at_rest(-30.0, 1.0, 33);
  two.sensor = 2;
  auto sim1 = make_simulator(one), sim2 = make_simulator(two);
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  sim::SimFrame a, b;
  bool sent = false;
  while (sim1.next(a) && sim2.next(b)) {
    harness.feed(a.frame, a.angle_deg);
    harness.feed(b.frame, b.angle_deg);
    if (!sent && a.time_ns >= 500'000'000) {
      harness.feed(harness.command(2, kSetZero, 60, b.frame.timestamp_ns + 100'000));
      sent = true;
    }
  }
  EXPECT_TRUE(harness.acks[0].empty());
  ASSERT_EQ(harness.acks[1].size(), 1u);
  EXPECT_EQ(harness.acks[1][0].result, kDone);
  EXPECT_NEAR(harness.angles[0].back().angle_deg, 45.0, 2.0);  // uncalibrated: raw atan2
  EXPECT_EQ(harness.gateway().pipelines()[0].persist_state().zero_offset_deg, 0.0);
  EXPECT_NEAR(harness.angles[1].back().angle_deg, 0.0, 0.1);
}

}  // namespace
}  // namespace anglegw::gateway
