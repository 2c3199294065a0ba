#include "anglegw/gateway/live.hpp"

#include <pthread.h>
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
#include <memory>
#include <optional>

#include "anglegw/gateway/output_queue.hpp"
#include "anglegw/protocol/transport.hpp"

#ifdef ANGLEGW_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace anglegw::gateway {

namespace {

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kSendRetryNs = 1'000'000;  // a refused send is tried again this much later

std::int64_t clock_ns(clockid_t clock) {
  timespec now{};
  clock_gettime(clock, &now);
  return std::int64_t{now.tv_sec} * 1'000'000'000 + now.tv_nsec;
}
std::int64_t monotonic_ns() { return clock_ns(CLOCK_MONOTONIC); }

// Owns a file descriptor.
class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { reset(); }
  void reset(int fd = -1) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = fd;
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

std::vector<protocol::CanFilter> input_filters(const Gateway& gateway) {
  std::vector<protocol::CanFilter> filters;
  for (const protocol::FrameKey& key : gateway.input_keys()) {
    filters.push_back(key.extended ? protocol::CanFilter::extended_id(key.id) : protocol::CanFilter::standard(key.id));
  }
  return filters;
}

// SIGTERM, SIGINT and SIGHUP blocked while the loop lives, for its signalfd. On the way out the
// pending ones are read (a second SIGTERM during the final flush must not kill the process with
// the default action when the mask is restored).
class BlockedSignals {
 public:
  BlockedSignals() {
    sigemptyset(&set_);
    for (int signal : {SIGTERM, SIGINT, SIGHUP}) sigaddset(&set_, signal);
    ok_ = pthread_sigmask(SIG_BLOCK, &set_, &previous_) == 0;
  }
  BlockedSignals(const BlockedSignals&) = delete;
  BlockedSignals& operator=(const BlockedSignals&) = delete;
  ~BlockedSignals() {
    if (!ok_) return;
    const timespec none{};
    while (sigtimedwait(&set_, nullptr, &none) > 0) {
    }
    pthread_sigmask(SIG_SETMASK, &previous_, nullptr);
  }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] const sigset_t& set() const { return set_; }

 private:
  sigset_t set_{};
  sigset_t previous_{};
  bool ok_ = false;
};

class EventLoop {
 public:
  static Result<std::unique_ptr<EventLoop>, Error> create(Gateway& gateway, const LiveOptions& options);
  ~EventLoop() { gateway_.flush_stores(); }  // every way out

  Result<LiveSummary, Error> run();

 private:
  EventLoop(Gateway& gateway, const LiveOptions& options)
      : gateway_(gateway), options_(options), queue_(options.output_queue_frames) {}
  Result<void, Error> open_transports();
  Result<void, Error> open_event_sources();
  protocol::Transport& output() { return separate_output_ ? *separate_output_ : *input_; }

  // One handler per source.
  void on_input();
  void on_command_done();
  void on_output_link();
  void on_timer();
  void on_signals();
  void reload();
  // After every wake-up: the cyclic frames due, sends, persistence, statistics, watchdog.
  void after_wakeup(std::int64_t now_ns);

  void queue_outputs();
  void send_queued();
  void count_dropped(const protocol::Frame& frame);
  void arm_timer();
  void print_stats();
  void set_stats_period(double seconds, std::int64_t now_ns);

  Gateway& gateway_;
  LiveOptions options_;
  BlockedSignals signals_;
  std::optional<protocol::Transport> input_;
  std::optional<protocol::Transport> separate_output_;
  Fd signal_fd_, timer_fd_, epoll_fd_;

  std::array<protocol::Frame, 64> received_{};
  OutputBuffer out_;
  OutputQueue queue_;
  FrameTimes frame_times_;
  std::int64_t wake_ns_ = 0;  // CLOCK_MONOTONIC of this wake-up (read with the input, else after)
  bool have_wake_time_ = false;
  std::int64_t stop_ns_ = kNever;
  std::int64_t stats_period_ns_ = 0;
  std::int64_t next_stats_ns_ = kNever;
  std::int64_t watchdog_period_ns_ = 0;
  std::int64_t next_watchdog_ns_ = kNever;
  std::int64_t retry_ns_ = kNever;  // queued frames the kernel refused: send again then
  std::int64_t armed_ns_ = -1;
  std::uint64_t queue_dropped_ = 0;
  bool running_ = true;
  std::optional<Error> stdout_error_;  // --stats could not be written: ends the loop
  LiveSummary summary_;
};

Result<std::unique_ptr<EventLoop>, Error> EventLoop::create(Gateway& gateway, const LiveOptions& options) {
  std::unique_ptr<EventLoop> loop(new EventLoop(gateway, options));
  if (!loop->signals_.ok()) return unexpected(Error::io("cannot block SIGTERM, SIGINT and SIGHUP"));
  if (auto opened = loop->open_transports(); !opened) return unexpected(opened.error());
  if (auto sources = loop->open_event_sources(); !sources) return unexpected(sources.error());
  gateway.start();  // the start records, before the first frame can arrive
  return loop;
}

Result<void, Error> EventLoop::open_transports() {
  const config::GatewayConfig& config = gateway_.config();
  protocol::TransportOptions input_options;
  input_options.interface = config.iface_in;
  input_options.filters = input_filters(gateway_);
  input_options.receive_error_frames = true;
  input_options.deliver_error_frames = false;
  input_options.receive_buffer_bytes = 1 << 20;  // absorb bursts; the kernel counts what still overflows
  auto input = protocol::Transport::open(input_options);
  if (!input) return unexpected(protocol::to_error(input.error()));
  input_.emplace(std::move(input.value()));
  input_->set_event_handler(log_transport_event);
  if (config.iface_out != config.iface_in) {
    protocol::TransportOptions output_options;
    output_options.interface = config.iface_out;
    output_options.receive_nothing = true;
    output_options.receive_error_frames = true;
    output_options.deliver_error_frames = false;
    auto output = protocol::Transport::open(output_options);
    if (!output) return unexpected(protocol::to_error(output.error()));
    separate_output_.emplace(std::move(output.value()));
    separate_output_->set_event_handler(log_transport_event);
  }
  if (gateway_.any_fd_output() && !output().fd_enabled()) {
    return unexpected(Error::usage(config.iface_out + ": an output message is CAN FD but the interface is classic CAN"));
  }
  return {};
}

Result<void, Error> EventLoop::open_event_sources() {
  signal_fd_.reset(signalfd(-1, &signals_.set(), SFD_NONBLOCK | SFD_CLOEXEC));
  timer_fd_.reset(timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
  epoll_fd_.reset(epoll_create1(EPOLL_CLOEXEC));
  if (signal_fd_.get() < 0 || timer_fd_.get() < 0 || epoll_fd_.get() < 0) {
    return unexpected(Error::io(std::string("event loop: ") + std::strerror(errno)));
  }
  for (const int fd : {input_->fd(), signal_fd_.get(), timer_fd_.get(), separate_output_ ? separate_output_->fd() : -1,
                       gateway_.command_done_fd()}) {
    if (fd < 0) continue;
    epoll_event event{};
    event.events = EPOLLIN;
    event.data.fd = fd;
    if (epoll_ctl(epoll_fd_.get(), EPOLL_CTL_ADD, fd, &event) != 0) {
      return unexpected(Error::io(std::string("epoll: ") + std::strerror(errno)));
    }
  }
  return {};
}

Result<LiveSummary, Error> EventLoop::run() {
#ifdef ANGLEGW_HAVE_SYSTEMD
  std::uint64_t watchdog_usec = 0;
  if (sd_watchdog_enabled(0, &watchdog_usec) > 0) watchdog_period_ns_ = static_cast<std::int64_t>(watchdog_usec) * 500;
  sd_notify(0, "READY=1");
#endif
  const config::GatewayConfig& config = gateway_.config();
  spdlog::info("running: input {}, output {}, {} sensor(s)", config.iface_in, config.iface_out,
               gateway_.pipelines().size());
  const std::int64_t start_ns = monotonic_ns();
  if (options_.duration_s > 0) stop_ns_ = start_ns + static_cast<std::int64_t>(options_.duration_s * 1e9);
  set_stats_period(config.stats_interval_s, start_ns);
  if (watchdog_period_ns_ > 0) next_watchdog_ns_ = start_ns + watchdog_period_ns_;
  gateway_.tick(start_ns, out_);  // starts the cyclic schedules of the sensors
  queue_outputs();

  while (running_) {
    arm_timer();
    std::array<epoll_event, 8> events{};
    const int ready = epoll_wait(epoll_fd_.get(), events.data(), static_cast<int>(events.size()), -1);
    if (ready < 0) {
      if (errno == EINTR) continue;
      return unexpected(Error::io(std::string("epoll_wait: ") + std::strerror(errno)));
    }
    have_wake_time_ = false;
    for (int e = 0; e < ready; ++e) {
      const int fd = events[static_cast<std::size_t>(e)].data.fd;
      if (fd == input_->fd()) on_input();
      else if (separate_output_ && fd == separate_output_->fd()) on_output_link();
      else if (fd == timer_fd_.get()) on_timer();
      else if (fd == signal_fd_.get()) on_signals();
      else if (fd == gateway_.command_done_fd()) on_command_done();
    }
    if (!have_wake_time_) {
      wake_ns_ = monotonic_ns();
      have_wake_time_ = true;
    }
    after_wakeup(wake_ns_);
  }
#ifdef ANGLEGW_HAVE_SYSTEMD
  sd_notify(0, "STOPPING=1");
#endif
  send_queued();
  gateway_.flush_stores();
  if (stdout_error_) return unexpected(*stdout_error_);
  return summary_;
}

// Drains the socket: recvmmsg batches until the queue is empty; each batch is processed and its
// outputs sent before the next is read (low latency, batched under load).
void EventLoop::on_input() {
  for (;;) {
    auto count = input_->receive_batch(received_);
    if (!count) {
      spdlog::error("{}", count.error().message);
      break;
    }
    if (count.value() == 0) break;
    wake_ns_ = monotonic_ns();
    have_wake_time_ = true;
    frame_times_.begin_batch(wake_ns_);
    for (std::size_t i = 0; i < count.value(); ++i) {
      gateway_.process(received_[i], frame_times_.loop_time(received_[i].timestamp_ns), out_);
      queue_outputs();
    }
    summary_.received += count.value();
    send_queued();
    // A short batch emptied the queue: epoll (level-triggered) reports what came since, so no
    // second recvmmsg just to hear EAGAIN.
    if (count.value() < received_.size()) break;
  }
  gateway_.set_bus_state(bus_value(*input_));
}

void EventLoop::on_output_link() {
  std::array<protocol::Frame, 1> ignored{};
  (void)separate_output_->receive_batch(ignored);  // link and bus events only
}

void EventLoop::on_timer() {
  std::uint64_t expirations = 0;
  (void)!read(timer_fd_.get(), &expirations, sizeof expirations);
  armed_ns_ = -1;
}

void EventLoop::on_signals() {
  signalfd_siginfo info{};
  while (read(signal_fd_.get(), &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
    if (info.ssi_signo == SIGHUP) {
      reload();
      continue;
    }
    spdlog::info("signal {}: stopping", info.ssi_signo);
    summary_.stop_signal = static_cast<int>(info.ssi_signo);
    running_ = false;
  }
}

void EventLoop::reload() {
  spdlog::info("SIGHUP: reloading configuration and calibration stores");
  if (!options_.reload_config) return;
  auto config = options_.reload_config();
  if (!config) {
    spdlog::error("reload failed, keeping the running configuration: {}", config.error().message);
    return;
  }
  if (auto reloaded = gateway_.reload(config.value(), output().fd_enabled()); !reloaded) {
    spdlog::error("reload refused, keeping the running configuration: {}", reloaded.error().message);
    return;
  }
  if (auto filtered = input_->set_filters(input_filters(gateway_)); !filtered) {
    spdlog::error("reload: input filters: {}", filtered.error().message);
  }
  spdlog::set_level(spdlog::level::from_str(gateway_.config().log_level));
  set_stats_period(gateway_.config().stats_interval_s, monotonic_ns());
  spdlog::info("reloaded");
}

// The store writer finished a command's write: reset the eventfd; after_wakeup() answers it.
void EventLoop::on_command_done() {
  std::uint64_t count = 0;
  [[maybe_unused]] const auto drained = ::read(gateway_.command_done_fd(), &count, sizeof count);
}

void EventLoop::after_wakeup(std::int64_t now_ns) {
  // Commands whose freshness is durable now take effect and are answered (lock-free check).
  gateway_.answer_commands(now_ns, out_);
  queue_outputs();
  // Due frames, and the start of the schedules of sensors a reload added (kNever until started).
  if (gateway_.next_deadline_ns() <= now_ns || gateway_.next_deadline_ns() == kNever) {
    gateway_.tick(now_ns, out_);
    queue_outputs();
  }
  if (!queue_.empty()) send_queued();
  gateway_.persist(now_ns);
  if (now_ns >= next_stats_ns_) {
    print_stats();
    next_stats_ns_ += stats_period_ns_;
    if (next_stats_ns_ <= now_ns) next_stats_ns_ = now_ns + stats_period_ns_;
  }
#ifdef ANGLEGW_HAVE_SYSTEMD
  if (now_ns >= next_watchdog_ns_) {
    sd_notify(0, "WATCHDOG=1");
    next_watchdog_ns_ = now_ns + watchdog_period_ns_;
  }
#endif
  if (now_ns >= stop_ns_) running_ = false;
}

// The frames of the last Gateway call into the output queue (the oldest give way when it is full).
void EventLoop::queue_outputs() {
  protocol::Frame dropped;
  for (std::size_t i = 0; i < out_.count; ++i) {
    if (queue_.push(out_.frames[i], dropped)) {
      ++queue_dropped_;
      count_dropped(dropped);
    }
  }
  out_.clear();
}

void EventLoop::send_queued() {
  if (queue_.empty()) {
    retry_ns_ = kNever;
    return;
  }
  protocol::Transport& transport = output();
  const auto waiting = queue_.waiting();
  auto sent = transport.send_without_waiting(waiting);
  std::size_t gone = sent ? sent.value() : 0;
  if (!sent) spdlog::error("{}", sent.error().message);
  summary_.sent += gone;
  // The transport dropped the rest (link not up, an invalid frame, an I/O error): count them.
  if (!sent || transport.link_state() != protocol::LinkState::kUp) {
    for (std::size_t i = gone; i < waiting.size(); ++i) count_dropped(waiting[i]);
    gone = waiting.size();
  }
  queue_.remove(gone);
  retry_ns_ = queue_.empty() ? kNever : monotonic_ns() + kSendRetryNs;
}

void EventLoop::count_dropped(const protocol::Frame& frame) {
  const int sensor = gateway_.sensor_index_of_output(frame);
  if (sensor >= 0) gateway_.add_dropped(static_cast<std::size_t>(sensor), 1);
  ++summary_.dropped;
}

// The timer for the earliest thing due: a cyclic frame, a send retry, stats, watchdog, the end
// (absolute CLOCK_MONOTONIC; a time already past fires at once).
void EventLoop::arm_timer() {
  const std::int64_t due = std::min({gateway_.next_deadline_ns(), retry_ns_, next_stats_ns_, next_watchdog_ns_, stop_ns_});
  if (due == kNever || due == armed_ns_ || due <= 0) return;
  itimerspec spec{};
  spec.it_value.tv_sec = static_cast<time_t>(due / 1'000'000'000);
  spec.it_value.tv_nsec = static_cast<long>(due % 1'000'000'000);
  timerfd_settime(timer_fd_.get(), TFD_TIMER_ABSTIME, &spec, nullptr);
  armed_ns_ = due;
}

void EventLoop::set_stats_period(double seconds, std::int64_t now_ns) {
  stats_period_ns_ = static_cast<std::int64_t>(seconds * 1e9);
  next_stats_ns_ = stats_period_ns_ > 0 ? now_ns + stats_period_ns_ : kNever;
}

// One JSON line; its timestamp is the wall clock's (a log line), read only here.
void EventLoop::print_stats() {
  const protocol::Transport& out = output();
  LinkStats io;
  io.input_interface = gateway_.config().iface_in;
  io.output_interface = gateway_.config().iface_out;
  io.received = input_->counters().received;
  io.kernel_dropped = input_->counters().kernel_dropped;
  io.error_frames = input_->counters().error_frames;
  io.link_transitions = input_->counters().link_transitions + (separate_output_ ? out.counters().link_transitions : 0);
  io.sent = out.counters().sent;
  io.send_dropped = out.counters().send_dropped;
  io.send_retries = out.counters().send_retries;
  io.queue_dropped = queue_dropped_;
  io.queued = queue_.waiting().size();
  const bool printed = std::printf("%s\n", gateway_.stats_json(clock_ns(CLOCK_REALTIME), &io).c_str()) >= 0;
  if (std::fflush(stdout) == 0 && printed) return;
  // The reader went away (`| head -1`): a normal stop. Another failure stops the loop too (the
  // counters cannot be delivered) and is the run's I/O error. Both save the stores first.
  const int error = errno;
  running_ = false;
  stdout_error_ = error == EPIPE ? Error::output_closed("stdout: the reader went away")
                                 : Error::io(std::string("stdout: ") + std::strerror(error));
}

}  // namespace

Result<LiveSummary, Error> run_live(Gateway& gateway, const LiveOptions& options) {
  if (!(options.duration_s >= 0 && options.duration_s <= kMaxLiveDurationS)) {  // NaN too
    gateway.flush_stores();
    return unexpected(Error::usage("duration must be in [0, 1e8] s"));
  }
  auto loop = EventLoop::create(gateway, options);
  if (!loop) {
    gateway.flush_stores();
    return unexpected(loop.error());
  }
  return loop.value()->run();
}

}  // namespace anglegw::gateway
