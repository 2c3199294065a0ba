// No wrong turn is ever flagged valid across unclean restarts (issue 13, item 1). A shaft sweeps
// ±1.5 turns without pause; a forked child runs a Gateway with persistence on its own store and is
// killed with SIGKILL after a random number of frames (or, two runs in five, stops cleanly), and
// the next child starts from what the store holds while the shaft kept moving (after a clean stop
// the shaft rests while the gateway is off: the documented assumption of
// restore_turn_after_clean_stop). Every ANGLE_OUT of every run is compared with the shaft: a valid
// frame whose angle is a turn or more off the reference is the defect. The reference is the EOL
// zero of the fresh store, and moves by whole turns only where the gateway says so (a TURN_UNKNOWN
// frame: the reset policy's re-base). Frames from the independent ideal sensor (ideal_sensor.hpp).

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "gateway_harness.hpp"
#include "ideal_sensor.hpp"

namespace anglegw::gateway {
namespace {

constexpr std::uint64_t kSeed = 20261218;
constexpr int kRestarts = 60;
constexpr std::int64_t kCycleNs = 1'000'000;  // SENSOR_RAW every 1 ms
constexpr double kSweepDeg = 540.0;           // ±1.5 turns
constexpr double kSweepPeriodS = 4.0;         // peak 848 °/s

double shaft_deg(double phase_s) { return kSweepDeg * std::sin(2.0 * std::numbers::pi * phase_s / kSweepPeriodS); }

// One published frame as the child reports it to the parent.
struct Record {
  double angle_deg;
  double truth_deg;
  std::uint8_t valid;
  std::uint8_t turn_unknown;
};

struct Run {
  std::int64_t log_start_ns;  // the frames' timestamps
  double phase_start_s;       // where on the sweep the shaft is at the first frame
  std::uint64_t frames;       // frames before the clean stop (clean runs only)
  bool clean;
};

struct LoopConfig {
  bool restore = false;
  config::TurnUnknownPolicy policy = config::TurnUnknownPolicy::kHold;
};

config::GatewayConfig loop_config(const std::filesystem::path& store, const LoopConfig& loop) {
  config::GatewayConfig config;
  config.calib_path = store.string();
  config.sensors[0].online = config::OnlineMethod::kOff;
  config.sensors[0].restore_turn_after_clean_stop = loop.restore;
  config.sensors[0].turn_unknown_policy = loop.policy;
  return config;
}

// The child: a gateway on the shaft, each ANGLE_OUT written to `fd`, until killed (or the clean
// stop after run.frames frames). Never returns.
[[noreturn]] void child_main(const std::filesystem::path& store, const LoopConfig& loop, const Run& run, int fd) {
  test::IdealSensor sensor;
  if (!sensor.open()) ::_exit(3);
  const protocol::ResolvedRoles& roles = sensor.roles();
  auto gateway = Gateway::create(loop_config(store, loop), [](const std::string&, bool) {}, true);
  if (!gateway) ::_exit(5);
  const auto* angle_out = roles.message(protocol::MessageSlot::kAngleOut);
  OutputBuffer out;
  for (std::uint64_t k = 0; !run.clean || k < run.frames; ++k) {
    const double truth = shaft_deg(run.phase_start_s + static_cast<double>(k) * 1e-3);
    const protocol::Frame frame = sensor.frame(truth, run.log_start_ns + static_cast<std::int64_t>(k) * kCycleNs);
    gateway.value()->process(frame, out);
    for (std::size_t i = 0; i < out.count; ++i) {
      const protocol::Frame& f = out.frames[i];
      if (f.id != angle_out->id) continue;
      const Record record{roles.read(protocol::Role::kAngle, f.payload()).value_or(NAN), truth,
                          static_cast<std::uint8_t>(roles.read(protocol::Role::kAngleValid, f.payload()).value_or(0)),
                          static_cast<std::uint8_t>(roles.read(protocol::Role::kTurnUnknown, f.payload()).value_or(0))};
      if (::write(fd, &record, sizeof record) != static_cast<ssize_t>(sizeof record)) ::_exit(6);
    }
    out.clear();
    gateway.value()->persist(frame.timestamp_ns);
  }
  gateway.value()->flush_stores();  // a clean stop (SIGTERM's way out)
  gateway.value().reset();
  ::_exit(0);
}

struct LoopResult {
  std::uint64_t frames = 0, valid = 0, valid_after_restart = 0, wrong_turn_valid = 0;
  std::uint64_t restored_valid = 0;  // valid frames of runs after a clean stop, before any re-base
  double worst_error_deg = 0.0;      // of valid frames, against the reference
};

// Runs kRestarts + 1 gateways on one store; each run's frames are compared with the shaft.
LoopResult kill_loop(const LoopConfig& loop) {
  test::TempDir dir;
  const std::filesystem::path store = dir.path() / "calib.json";
  EXPECT_TRUE(calib::save_calibration(store, test::IdealSensor::store()));
  std::mt19937_64 rng(kSeed);
  std::uniform_int_distribution<std::uint64_t> frames_before_kill(50, 3'000);
  std::uniform_real_distribution<double> downtime_s(0.02, 2.5);
  std::printf("kill -9 turn loop: seed %llu, %d restarts, restore_turn_after_clean_stop %d, policy %s\n",
              static_cast<unsigned long long>(kSeed), kRestarts, loop.restore ? 1 : 0,
              loop.policy == config::TurnUnknownPolicy::kReset ? "reset" : "hold");
  LoopResult result;
  Run run{1'700'000'000'000'000'000, 0.0, 0, false};
  double reference_deg = 0.0;  // published − shaft of a right turn: whole turns
  bool reference_known = true;
  bool after_clean_stop = false;
  for (int iteration = 0; iteration <= kRestarts; ++iteration) {
    run.clean = iteration % 5 == 0 || iteration % 5 == 1;  // clean stops, some in a row
    bool rebased = false;
    const std::uint64_t frames = frames_before_kill(rng);
    run.frames = frames;
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::close(fds[0]);
      child_main(store, loop, run, fds[1]);
    }
    ::close(fds[1]);
    Record record{};
    std::uint64_t read_frames = 0;
    bool killed = false;
    while (::read(fds[0], &record, sizeof record) == static_cast<ssize_t>(sizeof record)) {
      ++read_frames;
      ++result.frames;
      if (record.turn_unknown) {
        reference_known = false;  // the gateway says the turn is re-based (or unknown)
        rebased = true;
      }
      if (record.valid) {
        ++result.valid;
        if (iteration > 0) ++result.valid_after_restart;
        if (after_clean_stop && !rebased) ++result.restored_valid;
        const double offset = record.angle_deg - record.truth_deg;
        if (!reference_known) {
          reference_deg = 360.0 * std::round(offset / 360.0);
          reference_known = true;
        }
        const double error = std::fabs(offset - reference_deg);
        result.worst_error_deg = std::max(result.worst_error_deg, error);
        if (error > 180.0) ++result.wrong_turn_valid;
      }
      if (!run.clean && !killed && read_frames == frames) {
        ::kill(pid, SIGKILL);  // the frames already in the pipe are still read
        killed = true;
      }
    }
    ::close(fds[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (run.clean) {
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "run " << iteration;
    } else {
      EXPECT_TRUE(WIFSIGNALED(status)) << "run " << iteration << " ended before its kill";
    }
    // The shaft goes on sweeping while the gateway is down, except after a clean stop.
    const double ran_s = static_cast<double>(read_frames) * 1e-3;
    const double off_s = downtime_s(rng);
    run.log_start_ns += static_cast<std::int64_t>((ran_s + off_s) * 1e9);
    run.phase_start_s += ran_s + (run.clean ? 0.0 : off_s);
    after_clean_stop = run.clean;
  }
  std::printf("frames %llu, valid %llu (after a restart %llu, restored after a clean stop %llu), valid with a "
              "wrong turn %llu, worst valid error %.1f°\n",
              static_cast<unsigned long long>(result.frames), static_cast<unsigned long long>(result.valid),
              static_cast<unsigned long long>(result.valid_after_restart),
              static_cast<unsigned long long>(result.restored_valid),
              static_cast<unsigned long long>(result.wrong_turn_valid), result.worst_error_deg);
  return result;
}

TEST(TurnKillLoop, NoWrongTurnValidAfterKillNine) {
  const LoopResult result = kill_loop({});
  EXPECT_GT(result.valid, 0u) << "the first run (a store fresh from calibrate) publishes valid angles";
  EXPECT_EQ(result.wrong_turn_valid, 0u);
  EXPECT_EQ(result.valid_after_restart, 0u) << "without restore_turn_after_clean_stop every restart holds TURN_UNKNOWN";
}

TEST(TurnKillLoop, RestoreAfterCleanStopOnlyNoWrongTurnValid) {
  // The reset policy re-bases (flagged) after every kill; clean stops with a known turn restore it.
  const LoopResult result = kill_loop({true, config::TurnUnknownPolicy::kReset});
  EXPECT_GT(result.restored_valid, 0u) << "runs after a clean stop restore the turn";
  EXPECT_EQ(result.wrong_turn_valid, 0u);
  EXPECT_LT(result.worst_error_deg, 1.0);
}

TEST(TurnKillLoop, ResetPolicyNeverMovesTheTurnUnflagged) {
  const LoopResult result = kill_loop({false, config::TurnUnknownPolicy::kReset});
  EXPECT_GT(result.valid_after_restart, 0u) << "each re-base is flagged, then valid";
  EXPECT_EQ(result.restored_valid, 0u) << "without the option no run continues a stored turn";
  EXPECT_EQ(result.wrong_turn_valid, 0u);
}

}  // namespace
}  // namespace anglegw::gateway
