#pragma once
// The live event loop: epoll over the input and output transports, a timerfd on CLOCK_MONOTONIC
// for the cyclic frames, output retries, the statistics and the systemd watchdog, and a signalfd
// for SIGTERM/SIGINT (graceful stop, stores flushed) and SIGHUP (reload the configuration and the
// stores without dropping frames). One handler per source; nothing in the loop sleeps or waits
// for the bus: output waits in an OutputQueue (output_queue.hpp).
//
// Time: schedules, gaps and timeouts run on CLOCK_MONOTONIC, read once per received batch and per
// other wake-up; each frame's loop time follows the kernel's receive-time intervals, bounded by it
// (FrameTimes, output_queue.hpp), while the receive timestamps (CLOCK_REALTIME) stay on the frames for the
// sender-clock estimate. A step of the wall clock (NTP) therefore neither stops the cyclic frames
// nor looks like an input gap.

#include <cstddef>
#include <cstdint>
#include <functional>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/gateway.hpp"

namespace anglegw::gateway {

inline constexpr double kMaxLiveDurationS = 1e8;  // ~3 years

struct LiveOptions {
  // SIGHUP: produces the new configuration (file + the command line's overrides). Its
  // stats_interval_s and log_level apply too.
  std::function<Result<config::GatewayConfig, Error>()> reload_config;
  // For tests and `--duration`: stop after this many seconds (0: run until a signal), at most
  // kMaxLiveDurationS (run_live refuses anything else: a usage error).
  double duration_s = 0.0;
  // Output frames that may wait for the bus before the oldest is dropped (and counted).
  std::size_t output_queue_frames = 256;
};

struct LiveSummary {
  std::uint64_t received = 0;
  std::uint64_t sent = 0;
  std::uint64_t dropped = 0;
  int stop_signal = 0;  // the signal that ended the loop (0: duration elapsed)
};

// Runs until SIGTERM/SIGINT (or the duration); returns an error for start-up failures
// (interface missing, sockets) — I/O trouble while running is logged and survived. SIGTERM,
// SIGINT and SIGHUP are blocked for the loop's signalfd from the start (the store writer's thread
// takes none); the stores are flushed on every way out.
[[nodiscard]] Result<LiveSummary, Error> run_live(Gateway& gateway, const LiveOptions& options);

}  // namespace anglegw::gateway
