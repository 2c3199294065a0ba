// The gateway pipeline end to end, in process: simulator frames through a real Gateway with the
// shipped DBC and real calibration stores; ANGLE_OUT decoded with the real codec.

#include "anglegw/gateway/pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "anglegw/calib/store.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

using test::error_stats;
using test::GatewayHarness;
using test::make_simulator;

config::GatewayConfig config_in(const test::TempDir& dir) {
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  return config;
}

sim::SimulatorConfig sweep(double duration_s = 8.0) {
  sim::SimulatorConfig config;
  config.seed = 7;
  config.duration_s = duration_s;
  config.motion.kind = sim::MotionKind::kSineSweep;
  config.motion.sweep_turns = 1.5;
  config.motion.sweep_period_s = 4.0;
  return config;
}

TEST(Pipeline, CalibratedSensorPublishesTheTrueMultiTurnAngle) {
  test::TempDir dir;
  auto simulator = make_simulator(sweep());
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  const auto& out = harness.angles[0];
  ASSERT_EQ(out.size(), simulator.summary().sensor_frames) << "one ANGLE_OUT per SENSOR_RAW";
  // σ = 2 counts on A ≈ 10000: about 0.011° of noise per sample (seed 7).
  const auto stats = error_stats(out, 0, out.size());
  EXPECT_EQ(stats.count, out.size());
  EXPECT_LT(stats.rms, 0.03);
  EXPECT_LT(stats.peak, 0.12);
  double max_abs_angle = 0;
  for (const auto& a : out) {
    EXPECT_TRUE(a.calibrated);
    max_abs_angle = std::max(max_abs_angle, std::fabs(a.angle_deg));
  }
  EXPECT_GT(max_abs_angle, 500.0) << "the sweep spans ±1.5 turns";
  EXPECT_EQ(harness.crc_failures, 0);
  EXPECT_EQ(harness.counter_failures, 0);
}

TEST(Pipeline, UncalibratedSensorIsInvalidUntilItsFirstOnlineEstimate) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.seed = 11;
  sim_config.duration_s = 12.0;
  sim_config.motion.kind = sim::MotionKind::kConstantSpeed;
  sim_config.motion.speed_deg_s = 120.0;
  sim_config.sensor_model.params.offset_x = 400;   // 4 % of A
  sim_config.sensor_model.params.offset_y = -300;
  sim_config.sensor_model.params.amplitude_y = 9200;  // 8 % mismatch
  sim_config.sensor_model.params.phase_y_deg = 3.0;
  auto simulator = make_simulator(sim_config);
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  const auto& out = harness.angles[0];
  ASSERT_FALSE(out.empty());
  EXPECT_FALSE(out.front().valid) << "uncalibrated: the raw atan2 may be degrees off";
  EXPECT_FALSE(out.front().calibrated);
  std::size_t first_calibrated = 0;
  while (first_calibrated < out.size() && !out[first_calibrated].calibrated) ++first_calibrated;
  for (std::size_t i = 0; i < first_calibrated; ++i) ASSERT_FALSE(out[i].valid) << "frame " << i;
  EXPECT_TRUE(out.back().calibrated);
  EXPECT_TRUE(out.back().online_active);
  // The updates' bounded steps (5 % of A) converge within about 2.5 turns (7 s at 120 °/s).
  const auto after = error_stats(out, out.size() * 2 / 3, out.size(), true);
  // Raw atan2 with 4 % offsets and 8 % mismatch errs by degrees; the online conic fit leaves noise.
  EXPECT_LT(after.rms, 0.05);
  EXPECT_LT(after.peak, 0.2);
  EXPECT_GT(harness.gateway().pipelines()[0].counters().online_updates, 0u);
}

TEST(Pipeline, TemperatureTableFollowsARamp) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config = sweep(10.0);
  sim_config.temperature.kind = sim::TemperatureKind::kRamp;
  sim_config.temperature.ramp_from_c = -20.0;
  sim_config.temperature.ramp_to_c = 85.0;
  sim_config.temperature.ramp_duration_s = 10.0;
  sim_config.drift.offset_x_per_c = 2.0;  // 210 counts over the ramp
  sim_config.drift.amplitude_y_rel_per_c = -0.0008;
  auto simulator = make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {-20.0, 85.0})));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].online = config::OnlineMethod::kOff;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  const auto stats = error_stats(harness.angles[0], 0, harness.angles[0].size());
  EXPECT_LT(stats.rms, 0.03);
  EXPECT_LT(stats.peak, 0.12);
}

struct FaultCase {
  sim::FaultKind kind;
  std::uint32_t count;
};

class PipelineFaults : public ::testing::TestWithParam<FaultCase> {};

TEST_P(PipelineFaults, InjectedFaultIsCountedFlaggedAndNeverValid) {
  const FaultCase fault = GetParam();
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.seed = 3;
  sim_config.duration_s = 3.0;
  sim_config.motion.kind = sim::MotionKind::kConstantSpeed;
  sim_config.faults.push_back({fault.kind, 1.0, fault.count, 0.5, 3});
  auto simulator = make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  const auto injected = simulator.fault_counts()[fault.kind];
  ASSERT_GT(injected, 0u);
  const PipelineCounters& counters = harness.gateway().pipelines()[0].counters();
  const auto& out = harness.angles[0];
  std::size_t faulty_outputs = 0, invalid_faulty = 0, flagged = 0;
  for (const auto& a : out) {
    if (a.input_faulty) {
      ++faulty_outputs;
      if (!a.valid) ++invalid_faulty;
    }
    if (a.signal_fault || a.input_error) ++flagged;
  }
  switch (fault.kind) {
    case sim::FaultKind::kBadCrc:
      EXPECT_EQ(counters.e2e.crc_error, injected);
      EXPECT_EQ(invalid_faulty, faulty_outputs);
      break;
    case sim::FaultKind::kRepeated:
      EXPECT_EQ(counters.e2e.repeated, injected);
      EXPECT_EQ(invalid_faulty, injected) << "the copy is rejected, never used";
      break;
    case sim::FaultKind::kDropped:
      EXPECT_EQ(counters.e2e.lost_frames, injected);
      break;
    case sim::FaultKind::kCounterGap:
      // A skip of 2 values is within max_delta (3): accepted, the skipped values counted lost.
      EXPECT_EQ(counters.e2e.lost_frames, simulator.fault_counts().counter_values_skipped);
      break;
    case sim::FaultKind::kSaturated:
    case sim::FaultKind::kMagnetLoss:
      EXPECT_EQ(counters.status_faults, injected);
      EXPECT_EQ(invalid_faulty, faulty_outputs);
      break;
    case sim::FaultKind::kStuck:
      // Frozen x and y are plausible at first; after stuck_frames (100) they are flagged.
      EXPECT_GE(counters.stuck_faults, 3u * (fault.count - 100u));
      EXPECT_LE(counters.stuck_faults, 3u * (fault.count - 100u + 2u));
      break;
  }
  EXPECT_GT(flagged, 0u) << "the fault raised SIGNAL_FAULT or INPUT_ERROR";
  // INPUT_ERROR is held for 100 ms after an E2E event.
  if (fault.kind == sim::FaultKind::kBadCrc) {
    std::size_t held = 0;
    for (const auto& a : out) held += a.input_error ? 1 : 0;
    EXPECT_GE(held, 3u * 100u) << "three events, each holding INPUT_ERROR for 100 ms at 1 kHz";
  }
  // Every output frame passes an independent E2E check.
  EXPECT_EQ(harness.crc_failures, 0);
  EXPECT_EQ(harness.counter_failures, 0);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, PipelineFaults,
                         ::testing::Values(FaultCase{sim::FaultKind::kBadCrc, 2}, FaultCase{sim::FaultKind::kRepeated, 1},
                                           FaultCase{sim::FaultKind::kDropped, 2}, FaultCase{sim::FaultKind::kCounterGap, 2},
                                           FaultCase{sim::FaultKind::kSaturated, 5}, FaultCase{sim::FaultKind::kMagnetLoss, 5},
                                           FaultCase{sim::FaultKind::kStuck, 150}),
                         [](const ::testing::TestParamInfo<FaultCase>& param_info) {
                           return std::string(to_string(param_info.param.kind));
                         });

TEST(Pipeline, AngleStepFasterThanMaxRateIsASignalFault) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.duration_s = 2.0;
  sim_config.motion.kind = sim::MotionKind::kSteps;
  sim_config.motion.step_deg = 40.0;
  sim_config.motion.step_transition_s = 0.0;  // an instantaneous 40° jump: 40000 °/s at 1 kHz
  sim_config.motion.step_dwell_s = 0.5;
  auto simulator = make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  const auto& counters = harness.gateway().pipelines()[0].counters();
  EXPECT_GT(counters.step_faults, 0u);
  for (const auto& a : harness.angles[0]) {
    if (a.signal_fault) {
      EXPECT_FALSE(a.valid);
    }
  }
}

// Seen: CAN FD frames with SENSOR_RAW's id were taken as SENSOR_RAW (200 injected FD frames gave
// 222 signal faults, 56 lost, 19 repeated). Each injected frame here carries the next sensor
// frame's payload, correctly sealed: taken as SENSOR_RAW it would be accepted and the real frame
// after it rejected as repeated. A frame whose FD flag or length is not its message's is a length
// reject, counted, never decoded; the same for CALIB_CMD.
TEST(Pipeline, AFrameWhoseFdFlagOrLengthDoesNotMatchItsMessageIsALengthReject) {
  test::TempDir dir;
  auto simulator = make_simulator(sweep(2.0));
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  sim::SimFrame sim;
  std::size_t sensor_frames = 0, injected = 0;
  while (simulator.next(sim)) {
    if (sim.kind == sim::SimFrameKind::kSensor && ++sensor_frames % 10 == 0) {
      protocol::Frame odd = sim.frame;
      odd.timestamp_ns -= 100'000;
      if (injected % 2 == 0) {
        odd.flags |= protocol::kFlagFd;  // CAN FD, same id and length
      } else {
        odd.length = 6;  // classic, too short for SENSOR_RAW (8 bytes)
      }
      harness.feed(odd);
      ++injected;
    }
    harness.feed(sim.frame, sim.kind == sim::SimFrameKind::kSensor ? sim.angle_deg : std::nan(""), sim.faulty);
  }
  ASSERT_GE(injected, 200u);
  const auto counters = harness.gateway().pipelines()[0].counters();
  EXPECT_EQ(counters.e2e.length_error, injected) << "every odd frame is a length reject";
  EXPECT_EQ(counters.e2e.repeated, 0u) << "no real frame taken for a repeat of an odd one";
  EXPECT_EQ(counters.e2e.lost_frames, 0u);
  EXPECT_EQ(counters.signal_faults, 0u) << "an odd frame is never decoded";
  std::size_t valid = 0;
  for (const auto& a : harness.angles[0]) valid += a.valid ? 1 : 0;
  EXPECT_EQ(valid, sensor_frames) << "every real frame is used";

  // CALIB_CMD as CAN FD: refused (E2E) and counted, never executed.
  protocol::Frame command = harness.command(1, static_cast<int>(Command::kClearZero), 7, sim.frame.timestamp_ns + 1000);
  command.flags |= protocol::kFlagFd;
  harness.feed(command);
  ASSERT_FALSE(harness.acks[0].empty());
  EXPECT_EQ(harness.acks[0].back().result, static_cast<int>(CommandResult::kRefusedE2e));
  EXPECT_EQ(harness.gateway().pipelines()[0].counters().command_e2e.length_error, 1u);
}

TEST(Pipeline, NoValidAngleBeforeTheFirstFrameAndNoNaN) {
  test::TempDir dir;
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].mode = config::OutputMode::kCyclic;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  harness.tick_until(1'000'000'000);  // start the schedule at t = 1 s
  harness.tick_until(1'100'000'000);
  ASSERT_GE(harness.angles[0].size(), 9u);
  for (const auto& a : harness.angles[0]) {
    EXPECT_FALSE(a.valid);
    EXPECT_TRUE(a.input_stale);
    EXPECT_EQ(a.angle_deg, 0.0);
    EXPECT_EQ(a.rate_deg_s, 0.0);
  }
}

TEST(Pipeline, CyclicModeGoesStaleWhenInputStops) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.duration_s = 1.0;
  sim_config.motion.kind = sim::MotionKind::kConstantSpeed;
  auto simulator = make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].mode = config::OutputMode::kCyclic;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  ASSERT_GE(harness.angles[0].size(), 95u) << "10 ms cycle over 1 s";
  EXPECT_TRUE(harness.angles[0].back().valid);
  harness.tick_until(sim_config.epoch_ns + 1'200'000'000);
  EXPECT_TRUE(harness.angles[0].back().input_stale);
  EXPECT_FALSE(harness.angles[0].back().valid);
  EXPECT_EQ(harness.gateway().pipelines()[0].counters().input_timeouts, 1u);
}

// A sensor at 200 Hz whose DBC says 1 ms, received with ±0.6 ms of jitter (seed 91): the counter,
// not the DBC cycle, explains every gap. Lost frames are reported as lost, never as a resync, and
// only a silence longer than max_delta cycles resynchronises.
TEST(Pipeline, CounterExplainsGapsOfASenderSlowerThanItsDbcCycle) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.seed = 91;
  sim_config.rate_hz = 200.0;
  sim_config.duration_s = 4.0;
  sim_config.motion.kind = sim::MotionKind::kConstantSpeed;
  sim_config.faults.push_back({sim::FaultKind::kBadCrc, 0.5, 2, 0.0, 1});
  sim_config.faults.push_back({sim::FaultKind::kDropped, 1.5, 2, 0.0, 1});
  sim_config.faults.push_back({sim::FaultKind::kCounterGap, 2.0, 2, 0.0, 1});
  sim_config.faults.push_back({sim::FaultKind::kDropped, 3.0, 31, 0.0, 1});  // 160 ms: the counter wraps to delta 0
  auto simulator = make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  std::mt19937 jitter_rng(91);
  std::uniform_int_distribution<std::int64_t> jitter_ns(-600'000, 600'000);
  sim::SimFrame sim;
  while (simulator.next(sim)) {
    sim.frame.timestamp_ns += jitter_ns(jitter_rng);
    harness.feed(sim.frame, sim.angle_deg, sim.faulty);
  }
  const auto& counters = harness.gateway().pipelines()[0].counters();
  EXPECT_EQ(counters.e2e.crc_error, 2u);
  // 2 frames behind bad CRCs, 2 dropped, 2 counter values skipped: all within max_delta (3).
  EXPECT_EQ(counters.e2e.lost_frames, 6u);
  EXPECT_EQ(counters.e2e.resync, 1u) << "only the 160 ms silence, though its counter looks repeated";
  EXPECT_EQ(counters.e2e.repeated, 0u);
  EXPECT_EQ(counters.timeout_resyncs, 1u);
  EXPECT_EQ(counters.used, 800u - 2u - 2u - 31u) << "every frame received with a good CRC is used";
}

TEST(Pipeline, AngleBeyondTheSignalRangeSaturatesInvalid) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.duration_s = 7.0;
  sim_config.motion.kind = sim::MotionKind::kConstantSpeed;
  sim_config.motion.speed_deg_s = 720.0;  // 5040° after 7 s; ANGLE holds ±4194.304°
  auto simulator = make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  harness.run(simulator);
  const auto& last = harness.angles[0].back();
  EXPECT_FALSE(last.valid);
  EXPECT_NEAR(last.angle_deg, 4194.3035, 1e-3);
  EXPECT_GT(harness.gateway().pipelines()[0].counters().saturated, 0u);
}

TEST(Pipeline, TwoSensorsInOneGatewayStayApart) {
  test::TempDir dir;
  config::GatewayConfig config = config_in(dir);
  config.sensors = {config::SensorConfig{}, config::SensorConfig{}};
  config.sensors[1].number = 2;
  sim::SimulatorConfig one = sweep(2.0), two = sweep(2.0);
  two.sensor = 2;
  two.motion.kind = sim::MotionKind::kConstantSpeed;
  two.motion.speed_deg_s = -45.0;
  auto sim1 = make_simulator(one), sim2 = make_simulator(two);
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  sim::SimFrame a, b;
  bool more_a = sim1.next(a), more_b = sim2.next(b);
  while (more_a || more_b) {
    if (more_a && (!more_b || a.frame.timestamp_ns <= b.frame.timestamp_ns)) {
      harness.feed(a.frame, a.angle_deg);
      more_a = sim1.next(a);
    } else {
      harness.feed(b.frame, b.angle_deg);
      more_b = sim2.next(b);
    }
  }
  EXPECT_EQ(harness.angles[0].size(), sim1.summary().sensor_frames);
  EXPECT_EQ(harness.angles[1].size(), sim2.summary().sensor_frames);
  EXPECT_LT(harness.angles[1].back().angle_deg, -80.0) << "sensor 2 turned the other way";
}

// A configuration made in code (as command-line flags make one) is checked when the pipeline is
// created, every key against its range, not on the frame path.
TEST(Pipeline, CreationRefusesAValueOutOfRangeNamingTheKey) {
  test::TempDir dir;
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].rate_window_ms = 0.0;
  auto gateway = Gateway::create(config, [](const std::string&, bool) {}, false);
  ASSERT_FALSE(gateway);
  EXPECT_EQ(gateway.error().kind, ErrorKind::kBadData);
  EXPECT_NE(gateway.error().message.find("'rate_window_ms' must be in (0, 10000]"), std::string::npos)
      << gateway.error().message;
}

}  // namespace
}  // namespace anglegw::gateway
