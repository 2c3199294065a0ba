// The calibration store survives kill -9 at any moment: a forked child runs a Gateway with
// persistence on a fast sweep (the start record, then the online state at the shortest interval,
// 10 s of log time: kills within 40 s of log time land before, between and during writes), the
// parent kills it with SIGKILL after a random delay and
// checks that the store loads (main file or backup) with the EOL set intact and a sane turn state.
// The next child starts from what the previous one left, as a restarted gateway would.
// The kill moment is drawn in frames processed (then a few µs more), not in wall time, so that a
// loaded machine (sanitizers, CI) kills at as many different states as a quiet one.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <thread>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/sim/simulator.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

constexpr std::uint64_t kSeed = 20261213;
constexpr int kIterations = 40;
constexpr double kSweepTurns = 3.0;  // ±1080°, peak 1696 °/s (below the 2000 °/s plausibility limit)

sim::SimulatorConfig fast_sweep(std::uint64_t seed) {
  sim::SimulatorConfig config;
  config.seed = seed;
  config.duration_s = 100000.0;  // never runs out before the kill
  config.motion.kind = sim::MotionKind::kSineSweep;
  config.motion.sweep_turns = kSweepTurns;
  config.motion.sweep_period_s = 4.0;
  return config;
}

config::GatewayConfig crash_config(const std::filesystem::path& store) {
  config::GatewayConfig config;
  config.calib_path = store.string();
  config.sensors[0].online_persist_interval_s = 10.0;
  // Each child starts at 0° while the store holds wherever the last one was killed: re-base at
  // once (a turn change, so an urgent write) instead of holding TURN_UNKNOWN.
  config.sensors[0].turn_unknown_policy = config::TurnUnknownPolicy::kReset;
  return config;
}

// The child: a gateway on the sweep as fast as it can, until killed. Reports through `ready_fd`
// once the gateway was created from the store, and again after `frames_before_signal` frames.
// Never returns.
[[noreturn]] void child_main(const std::filesystem::path& store, int ready_fd, std::uint64_t seed,
                             std::uint64_t frames_before_signal) {
  auto gateway = Gateway::create(crash_config(store), [](const std::string&, bool) {}, true);
  if (!gateway) ::_exit(3);
  auto db = sim::load_simulator_dbc("");
  if (!db) ::_exit(4);
  auto simulator = sim::Simulator::create(fast_sweep(seed), std::move(db.value()));
  if (!simulator) ::_exit(5);
  const char ready = 'R';
  if (::write(ready_fd, &ready, 1) != 1) ::_exit(6);
  OutputBuffer out;
  sim::SimFrame sim;
  std::uint64_t frames = 0;
  while (simulator->next(sim)) {
    gateway.value()->process(sim.frame, out);
    out.clear();
    gateway.value()->persist(sim.frame.timestamp_ns);
    if (++frames == frames_before_signal) {
      const char progress = 'P';
      if (::write(ready_fd, &progress, 1) != 1) ::_exit(7);
      ::close(ready_fd);
    }
  }
  ::_exit(0);
}

TEST(StoreCrash, SurvivesKillNineAtAnyMoment) {
  test::TempDir dir;
  const std::filesystem::path store = dir.path() / "calib.json";
  auto reference = test::make_simulator(fast_sweep(1));
  const calib::SensorCalibration eol = test::truth_calibration(reference, {25.0});
  ASSERT_TRUE(calib::save_calibration(store, eol));

  std::mt19937_64 rng(kSeed);
  std::uniform_int_distribution<std::uint64_t> frames_before_kill(1, 40'000);  // up to 4 periodic writes
  std::uniform_int_distribution<int> delay_us(0, 2'000);
  std::printf("kill -9 loop: seed %llu, %d iterations\n", static_cast<unsigned long long>(kSeed), kIterations);
  std::set<long long> distinct_angles;
  int from_backup = 0, with_turn_state = 0;
  int first_turn_state = -1;  // the first iteration whose store held a turn state
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    int pipe_fds[2];
    ASSERT_EQ(::pipe(pipe_fds), 0);
    const std::uint64_t frames = frames_before_kill(rng);
    const int delay = delay_us(rng);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(pipe_fds[0]);
      child_main(store, pipe_fds[1], kSeed + static_cast<std::uint64_t>(iteration), frames);
    }
    ::close(pipe_fds[1]);
    char byte = 0;
    const bool started = ::read(pipe_fds[0], &byte, 1) == 1 && byte == 'R';
    const bool progressed = started && ::read(pipe_fds[0], &byte, 1) == 1 && byte == 'P';
    ::close(pipe_fds[0]);
    if (!progressed) {
      int status = 0;
      ::waitpid(pid, &status, 0);
      FAIL() << "iteration " << iteration << ": the child could not start a gateway from the store (exit "
             << (WIFEXITED(status) ? WEXITSTATUS(status) : -1) << (started ? ", after start-up" : "") << ")";
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "iteration " << iteration << ": the child ended before the kill";

    auto loaded = calib::load_calibration(store);
    ASSERT_TRUE(loaded) << "iteration " << iteration << " (killed " << delay << " µs after " << frames
                        << " frames): " << loaded.error().message;
    const calib::SensorCalibration& c = loaded->calibration;
    if (loaded->from_backup) ++from_backup;
    ASSERT_EQ(c.eol.size(), 1u) << "iteration " << iteration;
    EXPECT_EQ(c.eol[0].params.offset_x, eol.eol[0].params.offset_x) << "iteration " << iteration;
    EXPECT_EQ(c.eol[0].params.amplitude_y, eol.eol[0].params.amplitude_y) << "iteration " << iteration;
    EXPECT_EQ(c.zero_offset_deg, 0.0);
    // Once written, the turn state is never lost again: a restart from a store without one would
    // start at turn 0 instead of checking the new angle against the stored one.
    if (first_turn_state >= 0) {
      EXPECT_TRUE(c.has_turn_state) << "iteration " << iteration << ": the turn state written by iteration "
                                    << first_turn_state << " is gone";
    }
    if (c.has_turn_state) {
      if (first_turn_state < 0) first_turn_state = iteration;
      ++with_turn_state;
      // One consistent snapshot: the turn is the one whose (−180°, 180°] window holds the angle,
      // and the angle lies within the sweep.
      ASSERT_TRUE(std::isfinite(c.angle_deg)) << "iteration " << iteration;
      // (A child continues the last one's turn when it starts within ±90° of it, so the angle may
      // drift beyond one sweep over the iterations; bounded by the iterations so far.)
      EXPECT_LE(std::fabs(c.angle_deg), (iteration + 1) * (2 * kSweepTurns + 1) * 360.0) << "iteration " << iteration;
      EXPECT_EQ(c.turn_count, static_cast<std::int64_t>(std::ceil((c.angle_deg - 180.0) / 360.0)))
          << "iteration " << iteration << ": angle " << c.angle_deg;
      distinct_angles.insert(std::llround(c.angle_deg * 1000.0));
    }
  }
  std::printf("%d/%d stores with a turn state (the first after iteration %d), %zu distinct angles, %d loaded from "
              "the backup\n",
              with_turn_state, kIterations, first_turn_state, distinct_angles.size(), from_backup);
  // The children did write (otherwise the loop proved nothing): the stores held turn states and
  // changed over the loop. How many differ depends on how far the store writer got before the kill
  // (25 of 40 at -O2, 5 under ASan), so only a change is required.
  EXPECT_GE(with_turn_state, kIterations / 2);  // 36-40 of 40 under ASan: kills before the first write
  EXPECT_GE(distinct_angles.size(), 2u);
  // And the last store still starts a gateway.
  auto gateway = Gateway::create(crash_config(store), [](const std::string&, bool) {}, false);
  EXPECT_TRUE(gateway) << (gateway ? "" : gateway.error().message);
}

}  // namespace
}  // namespace anglegw::gateway
