// Two clocks, in process: each frame's kernel receive time (CLOCK_REALTIME, which NTP may step) and
// the loop's time (CLOCK_MONOTONIC), injected here. A step of the receive time by an hour, back
// or forward, must neither stop the cyclic frames nor look like an input gap (no resync, no
// INPUT_ERROR, no turn re-check); and the live loop's units: FrameTimes (receive time → loop time
// per batch) and OutputQueue (frames waiting for the bus).

#include <gtest/gtest.h>

#include "anglegw/gateway/sender_clock.hpp"

#include <cstdio>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/output_queue.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

constexpr std::int64_t kEpoch = 1'700'000'000'000'000'000;
constexpr std::int64_t kHourNs = 3'600'000'000'000;
constexpr std::int64_t kMonotonicStart = 5'000'000'000;  // the loop clock's reading at the first frame

struct SteppedRun {
  std::vector<protocol::Frame> outputs;
  PipelineCounters counters;
  std::size_t angles_after_step = 0, valid_after_step = 0, flagged_after_step = 0;
  double max_rate_after_step = 0.0;
};

// 2 s of a 90 °/s sensor at 1 kHz; from 1 s on its receive times are off by `step_ns` (a wall-clock
// step), while the loop's clock runs on. The gateway ticks at the loop's time.
SteppedRun run_with_step(std::int64_t step_ns, config::OutputMode mode) {
  test::TempDir dir;
  sim::SimulatorConfig sim_config;
  sim_config.seed = 91;
  sim_config.epoch_ns = kEpoch;
  sim_config.duration_s = 2.0;
  sim_config.motion.kind = sim::MotionKind::kConstantSpeed;
  sim_config.motion.speed_deg_s = 90.0;
  auto simulator = test::make_simulator(sim_config);
  EXPECT_TRUE(calib::save_calibration(dir / "calib.json", test::truth_calibration(simulator, {25.0})));
  config::GatewayConfig config;
  config.calib_path = (dir / "calib.json").string();
  config.sensors[0].mode = mode;
  test::GatewayHarness decoder(config, false);  // for the roles
  auto gateway = gateway::Gateway::create(config, [](const std::string&, bool) {}, false);
  EXPECT_TRUE(gateway);
  SteppedRun run;
  OutputBuffer out;
  const auto collect = [&](bool after_step) {
    for (std::size_t i = 0; i < out.count; ++i) {
      const protocol::Frame& frame = out.frames[i];
      run.outputs.push_back(frame);
      if (!after_step || frame.id != decoder.roles(1).message(protocol::MessageSlot::kAngleOut)->id) continue;
      const auto& roles = decoder.roles(1);
      ++run.angles_after_step;
      if (roles.read(protocol::Role::kAngleValid, frame.payload()).value_or(0) != 0) ++run.valid_after_step;
      if (roles.read(protocol::Role::kInputError, frame.payload()).value_or(0) != 0 ||
          roles.read(protocol::Role::kInputStale, frame.payload()).value_or(0) != 0 ||
          roles.read(protocol::Role::kTurnUnknown, frame.payload()).value_or(0) != 0) {
        ++run.flagged_after_step;
      }
      run.max_rate_after_step =
          std::max(run.max_rate_after_step, std::fabs(roles.read(protocol::Role::kAngleRate, frame.payload()).value_or(0)));
    }
    out.clear();
  };
  sim::SimFrame sim;
  (*gateway)->tick(kMonotonicStart, out);
  while (simulator.next(sim)) {
    const std::int64_t now_ns = kMonotonicStart + sim.time_ns;  // the loop's clock
    const bool after_step = sim.time_ns >= 1'000'000'000;
    while ((*gateway)->next_deadline_ns() <= now_ns) {
      (*gateway)->tick((*gateway)->next_deadline_ns(), out);
      collect(after_step);
    }
    protocol::Frame frame = sim.frame;
    if (after_step) frame.timestamp_ns += step_ns;
    (*gateway)->process(frame, now_ns, out);
    collect(after_step);
  }
  run.counters = (*gateway)->pipelines()[0].counters();
  std::printf("step %+lld s: %zu ANGLE_OUT after it, %zu valid, %zu flagged, resync %llu\n",
              static_cast<long long>(step_ns / 1'000'000'000), run.angles_after_step, run.valid_after_step,
              run.flagged_after_step, static_cast<unsigned long long>(run.counters.e2e.resync));
  return run;
}

TEST(WallClockStep, BackwardsTheCyclicFramesGoOn) {
  const SteppedRun run = run_with_step(-kHourNs, config::OutputMode::kCyclic);
  EXPECT_EQ(run.angles_after_step, 100u) << "one ANGLE_OUT per 10 ms of the loop's clock";
  EXPECT_EQ(run.valid_after_step, run.angles_after_step);
  EXPECT_EQ(run.flagged_after_step, 0u);
  EXPECT_EQ(run.counters.e2e.resync, 0u);
  EXPECT_EQ(run.counters.input_timeouts, 0u);
}

TEST(WallClockStep, ForwardIsNoInputGap) {
  const SteppedRun run = run_with_step(kHourNs, config::OutputMode::kEvent);
  EXPECT_EQ(run.angles_after_step, 1000u);
  EXPECT_EQ(run.valid_after_step, 1000u);
  EXPECT_EQ(run.flagged_after_step, 0u) << "no INPUT_ERROR, no TURN_UNKNOWN";
  EXPECT_EQ(run.counters.e2e.resync, 0u);
  EXPECT_EQ(run.counters.step_faults, 0u);
  EXPECT_LT(run.max_rate_after_step, 95.0) << "ANGLE_RATE stays the shaft's 90 °/s";
}

TEST(WallClockStep, BackwardsInEventModeToo) {
  const SteppedRun run = run_with_step(-kHourNs, config::OutputMode::kEvent);
  EXPECT_EQ(run.valid_after_step, 1000u);
  EXPECT_EQ(run.flagged_after_step, 0u);
  EXPECT_EQ(run.counters.e2e.resync, 0u);
  EXPECT_LT(run.max_rate_after_step, 95.0);
}

constexpr std::int64_t kWall = 1'700'000'000'000'000'000;  // receive times (CLOCK_REALTIME)
constexpr std::int64_t kMono = 10'000'000'000;               // the loop's clock

TEST(FrameTimes, TheKernelsIntervalsWhateverTheReadLatency) {
  FrameTimes times;
  times.begin_batch(kMono);
  EXPECT_EQ(times.loop_time(kWall), kMono);
  // Four frames received 1 ms apart, read together 25 ms after the last one (a slow wake-up).
  times.begin_batch(kMono + 29'000'000);
  EXPECT_EQ(times.loop_time(kWall + 1'000'000), kMono + 1'000'000);
  EXPECT_EQ(times.loop_time(kWall + 2'000'000), kMono + 2'000'000);
  EXPECT_EQ(times.loop_time(kWall + 4'000'000), kMono + 4'000'000) << "the latency is no gap";
  // A little ahead of the loop's clock (the first frame was read late): still the kernel's interval.
  times.begin_batch(kMono + 4'500'000);
  EXPECT_EQ(times.loop_time(kWall + 5'000'000), kMono + 5'000'000);
}

TEST(FrameTimes, AWallClockStepIsOneIntervalOutOfRange) {
  FrameTimes times;
  times.begin_batch(kMono);
  EXPECT_EQ(times.loop_time(kWall), kMono);
  // Back an hour: that interval counts as none, the next ones as the kernel says.
  times.begin_batch(kMono + 6'000'000);
  EXPECT_EQ(times.loop_time(kWall + 1'000'000 - kHourNs), kMono);
  EXPECT_EQ(times.loop_time(kWall + 2'000'000 - kHourNs), kMono + 1'000'000);
  // Forward an hour: at most what really passed (now), then the kernel's intervals again.
  times.begin_batch(kMono + 8'000'000);
  EXPECT_EQ(times.loop_time(kWall + 3'000'000 + kHourNs), kMono + 8'000'000);
  times.begin_batch(kMono + 10'000'000);
  EXPECT_EQ(times.loop_time(kWall + 4'000'000 + kHourNs), kMono + 9'000'000);
  // And never more than a second behind the loop's clock.
  times.begin_batch(kMono + 5'000'000'000);
  EXPECT_EQ(times.loop_time(kWall + 5'000'000 + kHourNs), kMono + 4'000'000'000);
}

protocol::Frame frame_with(std::uint32_t id) {
  protocol::Frame frame;
  frame.id = id;
  frame.length = 8;
  return frame;
}

TEST(OutputQueue, KeepsOrderAndDropsTheOldestWhenFull) {
  OutputQueue queue(4);
  protocol::Frame dropped;
  for (std::uint32_t id = 1; id <= 4; ++id) EXPECT_FALSE(queue.push(frame_with(id), dropped));
  EXPECT_TRUE(queue.push(frame_with(5), dropped));
  EXPECT_EQ(dropped.id, 1u) << "the oldest gives way";
  ASSERT_EQ(queue.waiting().size(), 4u);
  EXPECT_EQ(queue.waiting().front().id, 2u);
  EXPECT_EQ(queue.waiting().back().id, 5u);
  queue.remove(3);  // the kernel took three
  ASSERT_EQ(queue.waiting().size(), 1u);
  EXPECT_EQ(queue.waiting().front().id, 5u);
  for (std::uint32_t id = 6; id <= 8; ++id) EXPECT_FALSE(queue.push(frame_with(id), dropped));
  ASSERT_EQ(queue.waiting().size(), 4u) << "contiguous again after the wrap";
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(queue.waiting()[i].id, 5u + i);
  queue.remove(4);
  EXPECT_TRUE(queue.empty());
}

// A one-hour step of the receive clock inside the measurement window: the measured cycle stays the
// sender's 1 ms. Before: the step was measured as part of the cycle (3.6 s "per frame"), which made
// every later frame look like a multi-second silence to the plausibility and turn checks.
TEST(SenderClockStep, AReceiveClockStepIsNotMeasuredAsTheCycle) {
  SenderClock clock(1'000'000);
  protocol::E2eResult ok;
  ok.status = protocol::E2eStatus::kOk;
  std::int64_t rx = kWall, now = kMono;
  for (int i = 0; i < 500; ++i, rx += 1'000'000, now += 1'000'000) clock.advance(ok, true, rx, now);
  rx += kHourNs;
  for (int i = 0; i < 1500; ++i, rx += 1'000'000, now += 1'000'000) {
    const std::int64_t before = clock.sender_time_ns();
    clock.advance(ok, true, rx, now);
    ASSERT_NEAR(static_cast<double>(clock.period_ns()), 1e6, 1e3) << "frame " << i << " after the step";
    ASSERT_EQ(clock.sender_time_ns() - before, clock.period_ns()) << "frame " << i << " after the step";
  }
}

}  // namespace
}  // namespace anglegw::gateway
