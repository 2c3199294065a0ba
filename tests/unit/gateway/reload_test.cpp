// SIGHUP, in process: Gateway::reload() applies every changed key of the configuration, or refuses
// the whole reload naming the key that needs a restart, and carries each sensor's runtime state
// over (runtime_state.hpp). Each reloadable key has a test: the same input runs twice, once with a
// reload to the unchanged configuration (the reference) and once with a reload that changes the
// key; what follows the reload must differ as the key says. (The loop's own keys,
// stats_interval_s and log_level, are tested over vcan: tests/vcan/gateway_vcan_test.cpp.)

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "gateway_harness.hpp"
#include "test_paths.hpp"

namespace anglegw::gateway {
namespace {

using test::GatewayHarness;
using Mutation = std::function<void(config::GatewayConfig&)>;

constexpr std::int64_t kEpoch = 1'700'000'000'000'000'000;
constexpr double kReloadAtS = 1.0;
constexpr std::int64_t kMs = 1'000'000;

std::int64_t at(double t_s) { return kEpoch + static_cast<std::int64_t>(std::llround(t_s * 1e6)) * 1000; }

sim::SimulatorConfig constant(double speed_deg_s, double duration_s = 2.0, std::uint64_t seed = 81) {
  sim::SimulatorConfig config;
  config.seed = seed;
  config.epoch_ns = kEpoch;
  config.duration_s = duration_s;
  config.motion.kind = sim::MotionKind::kConstantSpeed;
  config.motion.speed_deg_s = speed_deg_s;
  return config;
}

sim::SimulatorConfig standstill(double duration_s = 2.0) {
  sim::SimulatorConfig config = constant(0.0, duration_s);
  config.motion.kind = sim::MotionKind::kStandstill;
  config.motion.start_deg = 40.0;
  return config;
}

// One run: the simulator's frames into a gateway, a reload at kReloadAtS (to the base
// configuration with `mutate` applied), then the rest of the frames.
struct ReloadRun {
  test::TempDir dir;
  config::GatewayConfig base;
  std::unique_ptr<GatewayHarness> harness;
  std::size_t angles_before = 0;  // ANGLE_OUT of sensor 1 before the reload
  std::size_t other_before = 0;
  PipelineCounters before{};      // sensor 1's counters just before the reload
  std::int64_t end_ns = 0;        // time of the last frame fed

  explicit ReloadRun(const sim::SimulatorConfig& sim_config, const Mutation& base_change = {}, bool calibrated = true,
               bool persist = false) {
    base.calib_path = (dir.path() / "calib.json").string();
    if (base_change) base_change(base);
    if (calibrated) {
      auto simulator = test::make_simulator(sim_config);
      EXPECT_TRUE(calib::save_calibration(dir.path() / "calib.json", test::truth_calibration(simulator, {25.0})));
    }
    harness = std::make_unique<GatewayHarness>(base, persist);
    std::printf("reload run: simulator seed %llu\n", static_cast<unsigned long long>(sim_config.seed));
  }
  GatewayHarness& h() { return *harness; }

  // Feeds `simulator` until (excluding) `until_ns`, or to its end.
  void feed(sim::Simulator& simulator, std::int64_t until_ns = std::numeric_limits<std::int64_t>::max(),
            const std::function<void(const sim::SimFrame&)>& each = {}) {
    sim::SimFrame frame;
    auto pending = pending_.find(&simulator);
    while (pending != pending_.end() || simulator.next(frame)) {
      if (pending != pending_.end()) {
        frame = pending->second;
        pending_.erase(pending);
        pending = pending_.end();
      }
      if (frame.frame.timestamp_ns >= until_ns) {
        pending_[&simulator] = frame;  // the first frame of the next call
        return;
      }
      h().feed(frame.frame, frame.angle_deg, frame.faulty);
      end_ns = frame.frame.timestamp_ns;
      if (each) each(frame);
    }
  }
  void reload(const Mutation& mutate, bool expect_ok = true) {
    angles_before = h().angles[0].size();
    other_before = h().other_frames.size();
    before = h().gateway().pipelines()[0].counters();
    config::GatewayConfig changed = base;
    if (mutate) mutate(changed);
    const auto reloaded = h().gateway().reload(h().keyed(changed));
    EXPECT_EQ(reloaded.has_value(), expect_ok) << (reloaded ? "reloaded" : reloaded.error().message);
  }
  // Simulator run with a reload at kReloadAtS.
  void run(sim::Simulator& simulator, const Mutation& mutate) {
    feed(simulator, at(kReloadAtS));
    reload(mutate);
    feed(simulator);
  }
  [[nodiscard]] std::vector<test::AngleOut> angles_after(int sensor = 1) {
    const auto& all = h().angles[static_cast<std::size_t>(sensor - 1)];
    return {all.begin() + static_cast<std::ptrdiff_t>(std::min(angles_before, all.size())), all.end()};
  }
  [[nodiscard]] PipelineCounters counters() { return h().gateway().pipelines()[0].counters(); }
  // Frames of `id` among the cyclic ones after the reload.
  [[nodiscard]] std::vector<protocol::Frame> other_after(std::uint32_t id) {
    std::vector<protocol::Frame> frames;
    for (std::size_t i = other_before; i < h().other_frames.size(); ++i) {
      if (h().other_frames[i].id == id) frames.push_back(h().other_frames[i]);
    }
    return frames;
  }

 private:
  std::map<const sim::Simulator*, sim::SimFrame> pending_;
};

// The reference and the changed run of one key over the same input.
struct Pair {
  std::unique_ptr<ReloadRun> reference, changed;
};
Pair run_pair(const sim::SimulatorConfig& sim_config, const Mutation& mutate, const Mutation& base_change = {},
              bool calibrated = true) {
  Pair pair;
  for (const bool change : {false, true}) {
    auto run = std::make_unique<ReloadRun>(sim_config, base_change, calibrated);
    auto simulator = test::make_simulator(sim_config);
    run->run(simulator, change ? mutate : Mutation{});
    (change ? pair.changed : pair.reference) = std::move(run);
  }
  return pair;
}

config::SensorConfig& sensor1(config::GatewayConfig& config) { return config.sensors.front(); }

std::size_t count_between(const std::vector<test::AngleOut>& angles, double from_s, double to_s) {
  return static_cast<std::size_t>(std::count_if(angles.begin(), angles.end(), [&](const test::AngleOut& a) {
    return a.timestamp_ns >= at(from_s) && a.timestamp_ns < at(to_s);
  }));
}

double rate_spread(const std::vector<test::AngleOut>& angles, double expected) {
  double sum = 0;
  for (const auto& a : angles) sum += (a.rate_deg_s - expected) * (a.rate_deg_s - expected);
  return std::sqrt(sum / static_cast<double>(std::max<std::size_t>(1, angles.size())));
}

// --- [[sensor]] keys ---------------------------------------------------------------------------

TEST(ReloadKey, Mode) {
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).mode = config::OutputMode::kCyclic; });
  EXPECT_GE(count_between(pair.reference->angles_after(), 1.2, 1.7), 495u) << "event: one per input frame";
  const std::size_t cyclic = count_between(pair.changed->angles_after(), 1.2, 1.7);
  EXPECT_GE(cyclic, 48u);
  EXPECT_LE(cyclic, 52u) << "cyclic at ANGLE_OUT's 10 ms";
}

TEST(ReloadKey, CycleMs) {
  const Mutation cyclic = [](auto& c) { sensor1(c).mode = config::OutputMode::kCyclic; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).cycle_ms = 25.0; }, cyclic);
  EXPECT_EQ(count_between(pair.reference->angles_after(), 1.2, 1.7), 50u);
  EXPECT_EQ(count_between(pair.changed->angles_after(), 1.2, 1.7), 20u);
}

// Cyclic mode, input stopped at 2 s: INPUT_STALE after `stale_timeout_cycles` input cycles.
bool stale_after_silence(ReloadRun& run, double silence_s) {
  run.h().tick_until(run.end_ns + static_cast<std::int64_t>(silence_s * 1e9));
  return run.h().angles[0].back().input_stale;
}

TEST(ReloadKey, StaleTimeoutCycles) {
  const Mutation cyclic = [](auto& c) { sensor1(c).mode = config::OutputMode::kCyclic; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).stale_timeout_cycles = 400.0; }, cyclic);
  EXPECT_TRUE(stale_after_silence(*pair.reference, 0.1)) << "3 cycles of 1 ms";
  EXPECT_FALSE(stale_after_silence(*pair.changed, 0.1)) << "400 cycles of 1 ms";
  EXPECT_TRUE(stale_after_silence(*pair.changed, 0.6));
}

TEST(ReloadKey, InputCycleMs) {
  const Mutation cyclic = [](auto& c) { sensor1(c).mode = config::OutputMode::kCyclic; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).input_cycle_ms = 100.0; }, cyclic);
  EXPECT_TRUE(stale_after_silence(*pair.reference, 0.1));
  EXPECT_FALSE(stale_after_silence(*pair.changed, 0.1)) << "3 cycles of the configured 100 ms";
  EXPECT_TRUE(stale_after_silence(*pair.changed, 0.5));
}

TEST(ReloadKey, RateWindowMs) {
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).rate_window_ms = 2.0; },
                       [](auto& c) { sensor1(c).rate_window_ms = 100.0; });
  const double smooth = rate_spread(pair.reference->angles_after(), 90.0);
  const double noisy = rate_spread(pair.changed->angles_after(), 90.0);
  std::printf("ANGLE_RATE spread: %.3f °/s over 100 ms, %.3f °/s over 2 ms\n", smooth, noisy);
  EXPECT_GT(noisy, 5.0 * smooth);
}

TEST(ReloadKey, MaxRateDegS) {
  const Mutation tight = [](auto& c) { sensor1(c).step_tolerance_deg = 0.01; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).max_rate_deg_s = 10.0; }, tight);
  EXPECT_EQ(pair.reference->counters().step_faults, 0u);
  EXPECT_EQ(pair.changed->before.step_faults, 0u);
  EXPECT_GT(pair.changed->counters().step_faults, 900u) << "90 °/s is beyond 10 °/s";
}

TEST(ReloadKey, StepToleranceDeg) {
  const Mutation slow = [](auto& c) { sensor1(c).max_rate_deg_s = 10.0; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).step_tolerance_deg = 0.01; }, slow);
  EXPECT_EQ(pair.reference->counters().step_faults, 0u) << "the 1° tolerance covers 0.09° steps";
  EXPECT_GT(pair.changed->counters().step_faults, 900u);
}

TEST(ReloadKey, StuckFrames) {
  sim::SimulatorConfig frozen = standstill();
  frozen.sensor_model.noise_sigma = 0.0;  // x and y repeat exactly: a stuck ADC
  auto pair = run_pair(frozen, [](auto& c) { sensor1(c).stuck_frames = 50; }, [](auto& c) { sensor1(c).stuck_frames = 0; });
  EXPECT_EQ(pair.reference->counters().stuck_faults, 0u);
  EXPECT_EQ(pair.changed->counters().stuck_faults, 1000u) << "every frame after the reload (the count carried on)";
}

TEST(ReloadKey, RadiusMin) {
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).radius_min = 1.2; });
  EXPECT_EQ(pair.reference->counters().radius_faults, 0u);
  EXPECT_EQ(pair.changed->counters().radius_faults, 1000u) << "a corrected radius of 1 is below 1.2";
}

TEST(ReloadKey, RadiusMax) {
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).radius_max = 0.8; });
  EXPECT_EQ(pair.reference->counters().radius_faults, 0u);
  EXPECT_EQ(pair.changed->counters().radius_faults, 1000u);
}

TEST(ReloadKey, DefaultTemperatureC) {
  const Mutation no_temperature = [](auto& c) { sensor1(c).roles["temperature"] = ""; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).default_temperature_c = 60.0; }, no_temperature);
  EXPECT_EQ(pair.reference->h().gateway().pipelines()[0].temperature_c(), 25.0);
  EXPECT_EQ(pair.changed->h().gateway().pipelines()[0].temperature_c(), 60.0);
  // GW_STATUS page 0 reports it.
  const auto& roles = pair.changed->h().roles(1);
  std::size_t pages = 0;
  for (const auto& frame : pair.changed->other_after(0x300)) {
    if (roles.read(protocol::Role::kStatusPage, frame.payload()).value_or(-1) != 0) continue;
    EXPECT_EQ(roles.read(protocol::Role::kStatusTemperature, frame.payload()).value_or(-1), 60.0);
    ++pages;
  }
  EXPECT_GE(pages, 1u);
}

TEST(ReloadKey, Online) {
  const Mutation off = [](auto& c) { sensor1(c).online = config::OnlineMethod::kOff; };
  auto pair = run_pair(constant(360.0, 4.0), [](auto& c) { sensor1(c).online = config::OnlineMethod::kRls; }, off,
                       /*calibrated=*/false);
  EXPECT_EQ(pair.reference->counters().online_updates, 0u);
  EXPECT_GT(pair.changed->counters().online_updates, 0u) << "RLS adapts after the reload";
  EXPECT_TRUE(pair.changed->angles_after().back().online_active);
}

TEST(ReloadKey, OnlinePersistIntervalS) {
  // Posts to the store writer (--stats store_posts): with 10 s the online state is posted every
  // 10 s of the 25 s run, with 86400 s never.
  const Mutation rarely = [](auto& c) { sensor1(c).online_persist_interval_s = 86'400; };
  std::uint64_t posts[2] = {0, 0};
  for (const bool change : {false, true}) {
    ReloadRun run(constant(360.0, 25.0), rarely, /*calibrated=*/false, /*persist=*/true);
    auto simulator = test::make_simulator(constant(360.0, 25.0));
    run.run(simulator, change ? Mutation([](auto& c) { sensor1(c).online_persist_interval_s = 10.0; }) : Mutation{});
    posts[change ? 1 : 0] = nlohmann::json::parse(run.h().gateway().stats_json(0))["store_posts"].get<std::uint64_t>();
    EXPECT_GT(run.counters().online_updates, 3u);
  }
  std::printf("store posts: %llu at 1e7 s, %llu at 0.01 s\n", static_cast<unsigned long long>(posts[0]),
              static_cast<unsigned long long>(posts[1]));
  EXPECT_GT(posts[1], posts[0]);
}

// SET_ZERO at 1.5 s: its ack's RESULT.
int set_zero_result(const sim::SimulatorConfig& sim_config, const Mutation& mutate) {
  ReloadRun run(sim_config);
  auto simulator = test::make_simulator(sim_config);
  run.feed(simulator, at(kReloadAtS));
  run.reload(mutate);
  run.feed(simulator, at(1.5));
  run.h().feed(run.h().command(1, static_cast<int>(Command::kSetZero), 9, at(1.5) + 100'000));
  run.feed(simulator);
  EXPECT_EQ(run.h().acks[0].size(), 1u);
  return run.h().acks[0].empty() ? -1 : run.h().acks[0].back().result;
}

TEST(ReloadKey, CommandsEnabled) {
  EXPECT_EQ(set_zero_result(standstill(), {}), static_cast<int>(CommandResult::kDone));
  EXPECT_EQ(set_zero_result(standstill(), [](auto& c) { sensor1(c).commands_enabled = false; }),
            static_cast<int>(CommandResult::kRefusedDisabled));
}

TEST(ReloadKey, SetZeroMaxRateDegS) {
  EXPECT_EQ(set_zero_result(constant(90.0), {}), static_cast<int>(CommandResult::kRefusedRateTooHigh));
  EXPECT_EQ(set_zero_result(constant(90.0), [](auto& c) { sensor1(c).set_zero_max_rate_deg_s = 1000.0; }),
            static_cast<int>(CommandResult::kDone));
}

TEST(ReloadKey, InputErrorHoldMs) {
  sim::SimulatorConfig faulty = constant(90.0);
  faulty.faults.push_back({sim::FaultKind::kBadCrc, 1.5, 1, 0.0, 1});
  auto pair = run_pair(faulty, [](auto& c) { sensor1(c).input_error_hold_ms = 10.0; });
  const auto flagged = [](ReloadRun& run) {
    const auto after = run.angles_after();
    return std::count_if(after.begin(), after.end(), [](const test::AngleOut& a) { return a.input_error; });
  };
  EXPECT_GE(flagged(*pair.reference), 99) << "INPUT_ERROR held 100 ms at 1 kHz";
  EXPECT_LE(flagged(*pair.changed), 13) << "held 10 ms";
  EXPECT_GE(flagged(*pair.changed), 9);
}

TEST(ReloadKey, CounterMaxDelta) {
  sim::SimulatorConfig gap = constant(90.0);
  gap.faults.push_back({sim::FaultKind::kCounterGap, 1.5, 2, 0.0, 1});  // a jump of 3
  auto pair = run_pair(gap, [](auto& c) { sensor1(c).counter_max_delta = 1; });
  EXPECT_EQ(pair.reference->counters().e2e.resync, 0u) << "a jump of 3 is within 3: 2 frames lost";
  EXPECT_EQ(pair.reference->counters().e2e.lost_frames, 2u);
  EXPECT_EQ(pair.changed->counters().e2e.resync, 1u) << "beyond 1: resynchronised";
}

// A long gap at 1.5 s with the wheel moved 120°: the turn cannot be trusted.
std::vector<test::AngleOut> after_long_gap(const Mutation& mutate) {
  ReloadRun run(constant(360.0, 1.5));
  auto moving = test::make_simulator(constant(360.0, 1.5));
  run.run(moving, mutate);
  const std::size_t before_gap = run.h().angles[0].size();
  sim::SimulatorConfig rest = standstill(0.3);
  rest.epoch_ns = run.end_ns + 300 * kMs;
  rest.motion.start_deg = run.h().angles[0].back().angle_deg + 120.0;
  auto resting = test::make_simulator(rest);
  run.feed(resting);
  const auto& all = run.h().angles[0];
  return {all.begin() + static_cast<std::ptrdiff_t>(before_gap), all.end()};
}

TEST(ReloadKey, TurnUnknownPolicy) {
  const auto held = after_long_gap({});
  const auto reset = after_long_gap([](auto& c) { sensor1(c).turn_unknown_policy = config::TurnUnknownPolicy::kReset; });
  ASSERT_EQ(held.size(), 300u);
  ASSERT_EQ(reset.size(), 300u);
  EXPECT_TRUE(held.back().turn_unknown) << "hold: unknown until SET_ZERO";
  EXPECT_TRUE(reset.front().turn_unknown) << "reset: flagged once";
  EXPECT_TRUE(reset.back().valid);
  EXPECT_FALSE(reset.back().turn_unknown);
}

TEST(ReloadKey, StatusCycleMs) {
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).status_cycle_ms = 20.0; });
  EXPECT_EQ(pair.reference->other_after(0x300).size(), 10u) << "1 s of GW_STATUS at 100 ms";
  EXPECT_EQ(pair.changed->other_after(0x300).size(), 50u) << "at 20 ms";
}

TEST(ReloadKey, ParamsCycleMs) {
  const Mutation online_off = [](auto& c) { sensor1(c).online = config::OnlineMethod::kOff; };
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).params_cycle_ms = 20.0; }, online_off);
  // A reload announces every page once (the parameters in force), then one page per cycle.
  EXPECT_EQ(pair.reference->other_after(0x310).size(), 7u + 9u);
  EXPECT_EQ(pair.changed->other_after(0x310).size(), 7u + 49u);
}

TEST(ReloadKey, Enabled) {
  // Both sensors' frames on the bus; sensor 2 is switched on by the reload.
  const Mutation two_sensors = [](auto& c) {
    config::SensorConfig second;
    second.number = 2;
    second.enabled = false;
    c.sensors.push_back(second);
  };
  sim::SimulatorConfig one = constant(90.0), two = constant(-45.0, 2.0, 82);
  two.sensor = 2;
  for (const bool change : {false, true}) {
    ReloadRun run(one, two_sensors);
    auto sim1 = test::make_simulator(one), sim2 = test::make_simulator(two);
    run.feed(sim1, at(kReloadAtS));
    run.feed(sim2, at(kReloadAtS));
    run.reload(change ? Mutation([](auto& c) { c.sensors[1].enabled = true; }) : Mutation{});
    run.feed(sim2);
    EXPECT_EQ(run.h().angles[1].size(), change ? 1000u : 0u) << "sensor 2's ANGLE_OUT_2 after the reload";
  }
}

TEST(ReloadKey, Number) {
  // The only sensor becomes sensor 2: it listens to SENSOR_RAW_2 from the reload on.
  sim::SimulatorConfig two = constant(90.0);
  two.sensor = 2;
  for (const bool change : {false, true}) {
    ReloadRun run(two, {}, /*calibrated=*/false);
    auto simulator = test::make_simulator(two);
    run.run(simulator, change ? Mutation([](auto& c) { sensor1(c).number = 2; }) : Mutation{});
    EXPECT_EQ(run.h().angles[1].size(), change ? 1000u : 0u);
  }
}

TEST(ReloadKey, Roles) {
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).roles["angle_valid"] = "ANGLE_VALID invert"; });
  // Decoded with the shipped layout: the bit now reads 0 for a valid angle.
  EXPECT_TRUE(pair.reference->angles_after().back().valid);
  EXPECT_FALSE(pair.changed->angles_after().back().valid);
  EXPECT_EQ(pair.changed->counters().used, pair.reference->counters().used) << "still every frame used";
}

TEST(ReloadKey, E2e) {
  // SENSOR_RAW now expected with another data id: the simulator's frames fail the CRC check.
  auto pair = run_pair(constant(90.0), [](auto& c) { sensor1(c).e2e["sensor_raw"] = "crc8h2f data_id=0x77"; });
  EXPECT_EQ(pair.reference->counters().e2e.crc_error, 0u);
  EXPECT_EQ(pair.changed->counters().e2e.crc_error, 1000u);
  EXPECT_FALSE(pair.changed->angles_after().back().valid);
}

// --- [gateway] keys ----------------------------------------------------------------------------

TEST(ReloadKey, Dbc) {
  // A copy of the shipped DBC whose GW_STATUS cycles every 25 ms instead of 100 ms.
  test::TempDir dir;
  std::string text = test::read_text(test::source_dir() / "dbc" / "anglegw.dbc");
  const std::string from = "BA_ \"GenMsgCycleTime\" BO_ 768 100;";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "BA_ \"GenMsgCycleTime\" BO_ 768 25;");
  test::write_text(dir / "fast-status.dbc", text);
  const std::string path = (dir / "fast-status.dbc").string();
  auto pair = run_pair(constant(90.0), [path](auto& c) { c.dbc_path = path; });
  EXPECT_EQ(pair.reference->other_after(0x300).size(), 10u);
  EXPECT_EQ(pair.changed->other_after(0x300).size(), 40u);
}

TEST(ReloadKey, Calib) {
  // From a store that does not exist (uncalibrated) to one with the sensor's EOL set.
  test::TempDir dir;
  const sim::SimulatorConfig sim_config = constant(90.0);
  auto truth = test::make_simulator(sim_config);
  ASSERT_TRUE(calib::save_calibration(dir / "eol.json", test::truth_calibration(truth, {25.0})));
  const std::string path = (dir / "eol.json").string();
  const Mutation online_off = [](auto& c) { sensor1(c).online = config::OnlineMethod::kOff; };
  auto pair = run_pair(sim_config, [path](auto& c) { c.calib_path = path; }, online_off, /*calibrated=*/false);
  EXPECT_FALSE(pair.reference->angles_after().back().calibrated);
  EXPECT_TRUE(pair.changed->angles_after().back().calibrated);
  EXPECT_EQ(pair.changed->h().gateway().pipelines()[0].calib_source(), CalibSource::kEol);
}

TEST(ReloadKey, StrictDbc) {
  // A DBC with a warning (two signals overlap): loads, and a reload that asks strict refuses it.
  test::TempDir dir;
  std::string text = test::read_text(test::source_dir() / "dbc" / "anglegw.dbc");
  const std::string message = "BO_ 192 REF_ANGLE: 6 REFERENCE\n";
  ASSERT_NE(text.find(message), std::string::npos);
  text.insert(text.find(message) + message.size(), " SG_ OVERLAP : 0|8@1+ (1,0) [0|255] \"\" GATEWAY\n");
  test::write_text(dir / "warning.dbc", text);
  const std::string path = (dir / "warning.dbc").string();
  ReloadRun run(constant(90.0), [path](auto& c) { c.dbc_path = path; });
  ASSERT_TRUE(run.h().ok());
  auto simulator = test::make_simulator(constant(90.0));
  run.feed(simulator, at(kReloadAtS));
  run.reload([](auto& c) { c.strict_dbc = true; }, /*expect_ok=*/false);
  run.feed(simulator);
  EXPECT_EQ(run.h().angles[0].size(), 2000u) << "the running configuration stays";
}

TEST(ReloadRefused, InterfacesNeedARestart) {
  for (const bool input : {true, false}) {
    ReloadRun run(standstill(1.5));
    auto simulator = test::make_simulator(standstill(1.5));
    run.feed(simulator, at(kReloadAtS));
    config::GatewayConfig changed = run.base;
    (input ? changed.iface_in : changed.iface_out) = "vcan9";
    const auto reloaded = run.h().gateway().reload(run.h().keyed(changed));
    ASSERT_FALSE(reloaded);
    EXPECT_EQ(reloaded.error().kind, ErrorKind::kUsage);
    EXPECT_NE(reloaded.error().message.find(input ? "[gateway] iface_in" : "[gateway] iface_out"), std::string::npos)
        << reloaded.error().message;
    EXPECT_NE(reloaded.error().message.find("restart"), std::string::npos);
    run.feed(simulator);
    EXPECT_EQ(run.h().angles[0].size(), 1500u) << "the running gateway is unchanged";
  }
}

// --- what the runtime state carries ------------------------------------------------------------

TEST(ReloadCarries, OnlineQualityBusStateAndTheAngle) {
  ReloadRun run(constant(360.0, 3.0), {}, /*calibrated=*/false);
  auto simulator = test::make_simulator(constant(360.0, 3.0));
  run.feed(simulator, at(2.0));
  auto& gateway = run.h().gateway();
  const double quality = gateway.pipelines()[0].online_quality();
  ASSERT_GT(quality, 0.0) << "RLS updated before the reload";
  gateway.set_bus_state(BusStateValue::kErrorPassive);
  const double angle = gateway.pipelines()[0].last_angle_deg();
  run.reload({});
  EXPECT_EQ(gateway.pipelines()[0].online_quality(), quality);
  EXPECT_EQ(gateway.pipelines()[0].last_angle_deg(), angle);
  run.h().tick_until(at(2.65));  // every GW_STATUS page once more, with no input to change them
  const auto& roles = run.h().roles(1);
  std::size_t pages = 0;
  for (const auto& frame : run.other_after(0x300)) {
    if (roles.read(protocol::Role::kStatusPage, frame.payload()).value_or(-1) != 0) continue;
    EXPECT_EQ(roles.read(protocol::Role::kBusState, frame.payload()).value_or(-1),
              static_cast<double>(BusStateValue::kErrorPassive));
    EXPECT_NEAR(roles.read(protocol::Role::kOnlineQuality, frame.payload()).value_or(-1), quality * 100.0, 1.0);
    ++pages;
  }
  EXPECT_GE(pages, 1u);
  run.feed(simulator);
  const auto after = run.angles_after();
  ASSERT_FALSE(after.empty());
  for (const auto& a : after) ASSERT_TRUE(a.valid);
  EXPECT_EQ(run.h().crc_failures, 0);
  EXPECT_EQ(run.h().counter_failures, 0) << "ANGLE_OUT's counter runs on across the reload";
}

TEST(ReloadCarries, AnInputTimeoutCountsOnce) {
  ReloadRun run(constant(90.0, 1.0), [](auto& c) { sensor1(c).mode = config::OutputMode::kCyclic; });
  auto simulator = test::make_simulator(constant(90.0, 1.0));
  run.feed(simulator);
  run.h().tick_until(run.end_ns + 100 * kMs);  // stale since 3 ms after the last frame
  ASSERT_EQ(run.counters().input_timeouts, 1u);
  run.reload({});
  run.h().tick_until(run.end_ns + 300 * kMs);
  EXPECT_EQ(run.counters().input_timeouts, 1u) << "still the same timeout";
  EXPECT_TRUE(run.h().angles[0].back().input_stale);
}

TEST(ReloadCarries, ANewCalibrationOnDiskApplies) {
  // The store is rewritten (a new EOL run) while the gateway runs; the reload takes it and keeps
  // the turn state, and does not overwrite it with the old sets (the daemon writes its stores).
  ReloadRun run(constant(90.0, 2.0), {}, /*calibrated=*/true, /*persist=*/true);
  auto simulator = test::make_simulator(constant(90.0, 2.0));
  run.feed(simulator, at(kReloadAtS));
  run.h().gateway().flush_stores();  // nothing of the gateway's own still to be written
  auto stored = calib::load_calibration(run.dir / "calib.json");
  ASSERT_TRUE(stored);
  calib::SensorCalibration updated = stored->calibration;
  updated.eol.front().params.offset_x += 50.0;  // a distinguishable set
  updated.eol.front().date = "2026-12-18T12:00:00Z";
  ASSERT_TRUE(calib::save_calibration(run.dir / "calib.json", updated));
  run.reload({});
  const auto& roles = run.h().roles(1);
  run.feed(simulator);
  bool seen = false;
  for (const auto& frame : run.other_after(0x310)) {
    if (roles.read(protocol::Role::kCalibPage, frame.payload()).value_or(-1) != 0) continue;
    EXPECT_NEAR(roles.read(protocol::Role::kOffsetX, frame.payload()).value_or(0), updated.eol.front().params.offset_x, 0.5);
    seen = true;
  }
  EXPECT_TRUE(seen) << "CALIB_PARAMS page 0 shows the new OFFSET_X";
  for (const auto& a : run.angles_after()) ASSERT_FALSE(a.turn_unknown);
}

}  // namespace
}  // namespace anglegw::gateway
