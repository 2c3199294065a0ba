#pragma once
// The simulator on a live bus: frame k leaves at start + t_k on CLOCK_MONOTONIC (absolute sleeps,
// no drift); frames already due go out together in one batch.

#include <csignal>
#include <cstdint>
#include <functional>
#include <string>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/sim/simulator.hpp"

namespace anglegw::sim {

struct RealtimeStats {
  std::uint64_t sent = 0;
  std::uint64_t send_dropped = 0;
  bool interrupted = false;  // `stop` became non-zero before the simulation ended
};

// Sends the simulator's frames to `iface` in real time until it ends or `stop` is set (by a
// signal handler). `observe` sees each frame as it is queued (logs, truth rows).
[[nodiscard]] Result<RealtimeStats, Error> send_in_real_time(Simulator& simulator, const std::string& iface,
                                                                   const std::function<void(const SimFrame&)>& observe,
                                                                   const volatile std::sig_atomic_t& stop);

// CLOCK_REALTIME now, in ns (the epoch of a live simulation).
[[nodiscard]] std::int64_t realtime_now_ns();

}  // namespace anglegw::sim
