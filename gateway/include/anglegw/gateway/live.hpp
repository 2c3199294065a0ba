#pragma once
// The live event loop: epoll over the input and output transports, a timerfd for the cyclic
// frames, the statistics and the systemd watchdog, and a signalfd for SIGTERM/SIGINT (graceful
// stop, stores flushed) and SIGHUP (reload config and stores without dropping frames).

#include <functional>
#include <string>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/gateway.hpp"

namespace anglegw::gateway {

struct LiveOptions {
  double stats_interval_s = 0.0;  // > 0: one JSON line of counters per interval on stdout
  // SIGHUP: produces the new configuration (file + the command line's overrides).
  std::function<Result<config::GatewayConfig, Error>()> reload_config;
  // For tests and `--duration`: stop after this many seconds (0: run until a signal).
  double duration_s = 0.0;
};

struct LiveSummary {
  std::uint64_t received = 0;
  std::uint64_t sent = 0;
  std::uint64_t dropped = 0;
  int stop_signal = 0;  // the signal that ended the loop (0: duration elapsed)
};

// Runs until SIGTERM/SIGINT (or the duration); returns an error for start-up failures
// (interface missing, sockets) — I/O trouble while running is logged and survived.
[[nodiscard]] Result<LiveSummary, Error> run_live(Gateway& gateway, const LiveOptions& options);

}  // namespace anglegw::gateway
