#include "anglegw/sim/realtime.hpp"

#include <time.h>

#include <array>
#include <cerrno>

#include "anglegw/protocol/transport.hpp"

namespace anglegw::sim {
namespace {

std::int64_t clock_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Sleeps until CLOCK_MONOTONIC reaches `target_ns`. False when interrupted by `stop`.
bool sleep_until(std::int64_t target_ns, const volatile std::sig_atomic_t& stop) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(target_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(target_ns % 1'000'000'000);
  for (;;) {
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (stop != 0) return false;
    if (rc != EINTR) return true;
  }
}

}  // namespace

std::int64_t realtime_now_ns() { return clock_ns(CLOCK_REALTIME); }

Result<RealtimeStats, Error> send_in_real_time(Simulator& simulator, const std::string& iface,
                                                     const std::function<void(const SimFrame&)>& observe,
                                                     const volatile std::sig_atomic_t& stop) {
  protocol::TransportOptions options;
  options.interface = iface;
  options.receive_nothing = true;
  options.want_fd = false;
  options.receive_error_frames = false;
  auto opened = protocol::Transport::open(options);
  if (!opened) return unexpected(protocol::to_error(opened.error()));
  protocol::Transport transport = std::move(opened).value();

  RealtimeStats stats;
  constexpr std::size_t kBatch = 32;
  std::array<protocol::Frame, kBatch> batch{};
  SimFrame pending;
  bool have = simulator.next(pending);
  const std::int64_t start_ns = clock_ns(CLOCK_MONOTONIC) + 2'000'000;  // 2 ms lead
  while (have && stop == 0) {
    if (!sleep_until(start_ns + pending.time_ns, stop)) break;
    std::size_t n = 0;
    const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    while (have && n < kBatch && start_ns + pending.time_ns <= now) {
      batch[n++] = pending.frame;
      observe(pending);
      have = simulator.next(pending);
    }
    auto sent = transport.send_batch(std::span<const protocol::Frame>(batch.data(), n));
    if (!sent) return unexpected(protocol::to_error(sent.error()));
    stats.sent += sent.value();
  }
  stats.interrupted = stop != 0;
  stats.send_dropped = transport.counters().send_dropped;
  return stats;
}

}  // namespace anglegw::sim
