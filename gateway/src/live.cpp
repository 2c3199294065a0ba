#include "anglegw/gateway/live.hpp"

#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <optional>

#include "anglegw/protocol/transport.hpp"

#ifdef ANGLEGW_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace anglegw::gateway {

namespace {

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

std::int64_t realtime_ns() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  return std::int64_t{now.tv_sec} * 1'000'000'000 + now.tv_nsec;
}

// Owns a file descriptor.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int get() const { return fd_; }

 private:
  int fd_;
};

BusStateValue bus_value(const protocol::Transport& transport) {
  if (transport.link_state() != protocol::LinkState::kUp) return BusStateValue::kInterfaceDown;
  switch (transport.bus_status().state) {
    case protocol::BusState::kErrorActive: return BusStateValue::kErrorActive;
    case protocol::BusState::kErrorWarning: return BusStateValue::kErrorWarning;
    case protocol::BusState::kErrorPassive: return BusStateValue::kErrorPassive;
    case protocol::BusState::kBusOff: return BusStateValue::kBusOff;
  }
  return BusStateValue::kErrorActive;
}

void log_transport_event(const protocol::TransportEvent& event) {
  std::array<char, 160> text{};
  const std::size_t length = protocol::describe(event, text);
  const bool bad = (event.kind == protocol::TransportEvent::Kind::kLinkChanged &&
                    event.link_after != protocol::LinkState::kUp) ||
                   (event.kind == protocol::TransportEvent::Kind::kBusStateChanged &&
                    event.bus.after != protocol::BusState::kErrorActive);
  if (bad) spdlog::warn("{}", std::string_view(text.data(), length));
  else spdlog::info("{}", std::string_view(text.data(), length));
}

}  // namespace

Result<LiveSummary, Error> run_live(Gateway& gateway, const LiveOptions& options) {
  const config::GatewayConfig& config = gateway.config();
  protocol::TransportOptions input_options;
  input_options.interface = config.iface_in;
  for (const protocol::FrameKey& key : gateway.input_keys()) {
    input_options.filters.push_back(key.extended ? protocol::CanFilter::extended_id(key.id)
                                                 : protocol::CanFilter::standard(key.id));
  }
  input_options.receive_error_frames = true;
  input_options.deliver_error_frames = false;
  input_options.receive_buffer_bytes = 1 << 20;  // absorb bursts; the kernel counts what still overflows
  auto input = protocol::Transport::open(input_options);
  if (!input) return unexpected(protocol::to_error(input.error()));
  input->set_event_handler(log_transport_event);

  std::optional<protocol::Transport> separate_output;
  if (config.iface_out != config.iface_in) {
    protocol::TransportOptions output_options;
    output_options.interface = config.iface_out;
    output_options.receive_nothing = true;
    output_options.receive_error_frames = true;
    output_options.deliver_error_frames = false;
    auto output = protocol::Transport::open(output_options);
    if (!output) return unexpected(protocol::to_error(output.error()));
    output->set_event_handler(log_transport_event);
    separate_output.emplace(std::move(output.value()));
  }
  protocol::Transport& output = separate_output ? *separate_output : *input;
  if (gateway.any_fd_output() && !output.fd_enabled()) {
    return unexpected(Error::usage(config.iface_out + ": an output message is CAN FD but the interface is classic CAN"));
  }

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  if (pthread_sigmask(SIG_BLOCK, &signals, nullptr) != 0) return unexpected(Error::io("cannot block signals"));
  Fd signal_fd(signalfd(-1, &signals, SFD_NONBLOCK | SFD_CLOEXEC));
  Fd timer_fd(timerfd_create(CLOCK_REALTIME, TFD_NONBLOCK | TFD_CLOEXEC));
  Fd epoll_fd(epoll_create1(EPOLL_CLOEXEC));
  if (signal_fd.get() < 0 || timer_fd.get() < 0 || epoll_fd.get() < 0) {
    return unexpected(Error::io(std::string("event loop: ") + std::strerror(errno)));
  }
  auto watch = [&](int fd) {
    epoll_event event{};
    event.events = EPOLLIN;
    event.data.fd = fd;
    return epoll_ctl(epoll_fd.get(), EPOLL_CTL_ADD, fd, &event) == 0;
  };
  if (!watch(input->fd()) || !watch(signal_fd.get()) || !watch(timer_fd.get()) ||
      (separate_output && !watch(separate_output->fd()))) {
    return unexpected(Error::io(std::string("epoll: ") + std::strerror(errno)));
  }

  std::int64_t watchdog_period_ns = 0;
#ifdef ANGLEGW_HAVE_SYSTEMD
  std::uint64_t watchdog_usec = 0;
  if (sd_watchdog_enabled(0, &watchdog_usec) > 0) watchdog_period_ns = static_cast<std::int64_t>(watchdog_usec) * 500;
  sd_notify(0, "READY=1");
#endif
  spdlog::info("running: input {}, output {}, {} sensor(s)", config.iface_in, config.iface_out,
               gateway.pipelines().size());

  const std::int64_t start_ns = realtime_ns();
  const std::int64_t stop_ns = options.duration_s > 0 ? start_ns + static_cast<std::int64_t>(options.duration_s * 1e9) : kNever;
  const std::int64_t stats_period_ns = static_cast<std::int64_t>(options.stats_interval_s * 1e9);
  std::int64_t next_stats_ns = stats_period_ns > 0 ? start_ns + stats_period_ns : kNever;
  std::int64_t next_watchdog_ns = watchdog_period_ns > 0 ? start_ns + watchdog_period_ns : kNever;
  std::int64_t armed_ns = -1;

  LiveSummary summary;
  std::array<protocol::Frame, 64> received{};
  OutputBuffer out;
  std::array<protocol::Frame, 256> to_send{};
  std::size_t pending = 0;

  auto flush_sends = [&]() {
    if (pending == 0) return;
    auto sent = output.send_batch({to_send.data(), pending});
    const std::size_t accepted = sent ? sent.value() : 0;
    if (!sent) spdlog::error("{}", sent.error().message);
    summary.sent += accepted;
    for (std::size_t i = accepted; i < pending; ++i) {
      const int sensor = gateway.sensor_index_of_output(to_send[i]);
      if (sensor >= 0) gateway.add_dropped(static_cast<std::size_t>(sensor), 1);
      ++summary.dropped;
    }
    pending = 0;
  };
  auto queue_outputs = [&]() {
    for (std::size_t i = 0; i < out.count; ++i) {
      if (pending == to_send.size()) flush_sends();
      to_send[pending++] = out.frames[i];
    }
    out.clear();
  };

  bool running = true;
  while (running) {
    // Arm the timer for the earliest thing due: a cyclic frame, stats, watchdog, the end.
    std::int64_t due = std::min({gateway.next_deadline_ns(), next_stats_ns, next_watchdog_ns, stop_ns});
    if (gateway.next_deadline_ns() == kNever) {
      gateway.tick(realtime_ns(), out);  // starts the cyclic schedules of idle sensors
      queue_outputs();
      due = std::min({gateway.next_deadline_ns(), next_stats_ns, next_watchdog_ns, stop_ns});
    }
    if (due != armed_ns && due != kNever) {
      itimerspec spec{};
      spec.it_value.tv_sec = static_cast<time_t>(due / 1'000'000'000);
      spec.it_value.tv_nsec = static_cast<long>(due % 1'000'000'000);
      timerfd_settime(timer_fd.get(), TFD_TIMER_ABSTIME, &spec, nullptr);
      armed_ns = due;
    }
    std::array<epoll_event, 8> events{};
    const int ready = epoll_wait(epoll_fd.get(), events.data(), static_cast<int>(events.size()), -1);
    if (ready < 0) {
      if (errno == EINTR) continue;
      return unexpected(Error::io(std::string("epoll_wait: ") + std::strerror(errno)));
    }
    std::int64_t newest_rx_ns = 0;  // kernel receive time of the newest frame of this wake-up
    for (int e = 0; e < ready; ++e) {
      const int fd = events[static_cast<std::size_t>(e)].data.fd;
      if (fd == input->fd()) {
        for (;;) {  // drain: recvmmsg batches until the queue is empty
          auto count = input->receive_batch(received);
          if (!count) {
            spdlog::error("{}", count.error().message);
            break;
          }
          if (count.value() == 0) break;
          for (std::size_t i = 0; i < count.value(); ++i) {
            newest_rx_ns = std::max(newest_rx_ns, received[i].timestamp_ns);
            gateway.process(received[i], out);
            if (out.count + 4 > OutputBuffer::kCapacity) queue_outputs();
          }
          summary.received += count.value();
          queue_outputs();
          flush_sends();  // one sendmmsg per received batch: low latency, batched under load
          // A short batch emptied the queue: epoll (level-triggered) reports what came since, so
          // no second recvmmsg just to hear EAGAIN.
          if (count.value() < received.size()) break;
        }
        gateway.set_bus_state(bus_value(*input));
      } else if (separate_output && fd == separate_output->fd()) {
        std::array<protocol::Frame, 1> ignored{};
        (void)separate_output->receive_batch(ignored);  // link events only
      } else if (fd == timer_fd.get()) {
        std::uint64_t expirations = 0;
        (void)!read(timer_fd.get(), &expirations, sizeof expirations);
        armed_ns = -1;
      } else if (fd == signal_fd.get()) {
        signalfd_siginfo info{};
        while (read(signal_fd.get(), &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
          if (info.ssi_signo == SIGHUP) {
            spdlog::info("SIGHUP: reloading configuration and calibration stores");
            if (!options.reload_config) continue;
            auto new_config = options.reload_config();
            if (!new_config) {
              spdlog::error("reload failed, keeping the running configuration: {}", new_config.error().message);
              continue;
            }
            if (new_config->iface_in != config.iface_in || new_config->iface_out != config.iface_out) {
              spdlog::warn("reload: interface changes take effect on restart only");
            }
            if (auto reloaded = gateway.reload(new_config.value()); !reloaded) {
              spdlog::error("reload failed, keeping the running configuration: {}", reloaded.error().message);
            } else {
              spdlog::info("reloaded");
            }
          } else {
            spdlog::info("signal {}: stopping", info.ssi_signo);
            summary.stop_signal = static_cast<int>(info.ssi_signo);
            running = false;
          }
        }
      }
    }
    // After frames, the newest one's receive time (CLOCK_REALTIME, the timer's clock) stands for
    // now: no clock read per wake-up under traffic (a syscall where there is no vDSO, as in UML).
    // A timer or signal wake-up without frames reads the clock.
    const std::int64_t now_ns = newest_rx_ns > 0 ? newest_rx_ns : realtime_ns();
    if (gateway.next_deadline_ns() <= now_ns) {
      gateway.tick(now_ns, out);
      queue_outputs();
    }
    flush_sends();
    gateway.persist(now_ns);
    if (now_ns >= next_stats_ns) {
      LinkStats io;
      io.input_interface = config.iface_in;
      io.output_interface = config.iface_out;
      io.received = input->counters().received;
      io.kernel_dropped = input->counters().kernel_dropped;
      io.error_frames = input->counters().error_frames;
      io.link_transitions = input->counters().link_transitions + (separate_output ? output.counters().link_transitions : 0);
      io.sent = output.counters().sent;
      io.send_dropped = output.counters().send_dropped;
      io.send_retries = output.counters().send_retries;
      std::printf("%s\n", gateway.stats_json(now_ns, &io).c_str());
      std::fflush(stdout);
      next_stats_ns += stats_period_ns;
      if (next_stats_ns <= now_ns) next_stats_ns = now_ns + stats_period_ns;
    }
#ifdef ANGLEGW_HAVE_SYSTEMD
    if (now_ns >= next_watchdog_ns) {
      sd_notify(0, "WATCHDOG=1");
      next_watchdog_ns = now_ns + watchdog_period_ns;
    }
#endif
    if (now_ns >= stop_ns) running = false;
  }
#ifdef ANGLEGW_HAVE_SYSTEMD
  sd_notify(0, "STOPPING=1");
#endif
  gateway.flush_stores();
  pthread_sigmask(SIG_UNBLOCK, &signals, nullptr);
  return summary;
}

}  // namespace anglegw::gateway
