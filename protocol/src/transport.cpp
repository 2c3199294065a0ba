// SocketCAN raw transport. See transport.hpp for the contract; notes on kernel behaviour:
// - bind() succeeds on an interface that is down; the socket then reports ENETDOWN once (sk_err)
//   and carries frames again as soon as the interface is up. The socket stays bound.
// - When the interface is unregistered, the kernel unbinds the socket and reports ENODEV once:
//   a re-created interface (new ifindex) needs a new socket, which this transport opens by itself.
// - While the link is up, the CAN socket's pending error wakes us; while it is not, an rtnetlink
//   socket (RTMGRP_LINK) in the same internal epoll set does. The state itself is always read
//   with ioctls (SIOCGIFINDEX/SIOCGIFFLAGS), so netlink messages need no parsing and an overrun
//   (ENOBUFS) of the netlink socket loses nothing.

#include "anglegw/protocol/transport.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

namespace anglegw::protocol {
namespace {

constexpr std::size_t kMaxBatchCapacity = 1024;
constexpr std::uint32_t kMaxBackoffUs = 5'000;

struct alignas(cmsghdr) CmsgSlot {
  unsigned char bytes[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 16];
};

std::int64_t monotonic_us() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000 + now.tv_nsec / 1000;
}

void sleep_us(std::uint32_t us) {
  timespec duration{static_cast<time_t>(us / 1'000'000), static_cast<long>(us % 1'000'000) * 1000};
  while (::nanosleep(&duration, &duration) != 0 && errno == EINTR) {
  }
}

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

TransportError system_error(TransportErrorCode code, std::string_view interface, const char* what, int error) {
  TransportError e;
  e.code = code;
  e.errno_value = error;
  e.message.append(interface).append(": ").append(what).append(": ").append(std::strerror(error));
  return e;
}

void to_kernel(const Frame& frame, canfd_frame& out) {
  std::memset(&out, 0, sizeof out);
  if (frame.is_error()) {
    out.can_id = (frame.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  } else if (frame.extended) {
    out.can_id = (frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    out.can_id = frame.id & CAN_SFF_MASK;
  }
  if (frame.is_rtr() && !frame.is_fd()) out.can_id |= CAN_RTR_FLAG;
  out.len = frame.length;
  if (frame.is_fd()) {
    if ((frame.flags & kFlagBrs) != 0) out.flags |= CANFD_BRS;
    if ((frame.flags & kFlagEsi) != 0) out.flags |= CANFD_ESI;
  }
  if (!frame.is_rtr()) std::memcpy(out.data, frame.data.data(), std::min<std::size_t>(frame.length, CANFD_MAX_DLEN));
}

void from_kernel(const canfd_frame& in, std::size_t bytes, Frame& out) {
  out.flags = 0;
  out.extended = false;
  if ((in.can_id & CAN_ERR_FLAG) != 0) {
    out.flags |= kFlagError;
    out.id = in.can_id & CAN_ERR_MASK;
  } else if ((in.can_id & CAN_EFF_FLAG) != 0) {
    out.extended = true;
    out.id = in.can_id & CAN_EFF_MASK;
  } else {
    out.id = in.can_id & CAN_SFF_MASK;
  }
  if (bytes == CANFD_MTU) {
    out.flags |= kFlagFd;
    if ((in.flags & CANFD_BRS) != 0) out.flags |= kFlagBrs;
    if ((in.flags & CANFD_ESI) != 0) out.flags |= kFlagEsi;
    out.length = std::min<std::uint8_t>(in.len, CANFD_MAX_DLEN);
  } else {
    if ((in.can_id & CAN_RTR_FLAG) != 0) out.flags |= kFlagRtr;
    out.length = std::min<std::uint8_t>(in.len, CAN_MAX_DLEN);
  }
  std::memcpy(out.data.data(), in.data, out.length);
  if (out.length < kMaxFdLength) std::memset(out.data.data() + out.length, 0, kMaxFdLength - out.length);
  if (out.is_rtr()) std::memset(out.data.data(), 0, kMaxFdLength);
}

}  // namespace

std::string_view to_string(LinkState state) {
  switch (state) {
    case LinkState::kUp: return "up";
    case LinkState::kDown: return "down";
    case LinkState::kRemoved: return "removed";
  }
  return "unknown";
}

std::size_t describe(const TransportEvent& event, std::span<char> out) {
  if (out.empty()) return 0;
  const int name_length = static_cast<int>(std::min<std::size_t>(event.interface.size(), 64));
  int n = 0;
  if (event.kind == TransportEvent::Kind::kLinkChanged) {
    const char* what = "";
    switch (event.link_after) {
      case LinkState::kUp: what = event.reopened ? "link up (socket reopened)" : "link up"; break;
      case LinkState::kDown:
        what = event.reopened ? "interface re-created but down (socket reopened), waiting" : "link down, waiting";
        break;
      case LinkState::kRemoved: what = "interface removed, waiting for it to be re-created"; break;
    }
    n = std::snprintf(out.data(), out.size(), "%.*s: %s", name_length, event.interface.data(), what);
  } else if (event.bus.restarted) {
    n = std::snprintf(out.data(), out.size(), "%.*s: controller restarted, bus %s", name_length,
                      event.interface.data(), to_string(event.bus.after).data());
  } else {
    n = std::snprintf(out.data(), out.size(), "%.*s: bus %s -> %s", name_length, event.interface.data(),
                      to_string(event.bus.before).data(), to_string(event.bus.after).data());
  }
  if (n < 0) return 0;
  return std::min(static_cast<std::size_t>(n), out.size() - 1);
}

struct Transport::Impl {
  TransportOptions options;
  int epoll_fd = -1;
  int sock = -1;
  int netlink = -1;
  int ctl = -1;  // AF_UNIX datagram socket for interface ioctls
  int bound_ifindex = 0;
  int mtu = 0;
  bool fd_enabled = false;
  LinkState link = LinkState::kUp;
  BusStatus bus;
  TransportCounters counters;
  TransportEventHandler handler;
  std::uint64_t overflow_base = 0;  // drops of sockets closed before this one
  std::uint32_t overflow_now = 0;   // last SO_RXQ_OVFL value of this socket
  std::uint32_t send_backoff_us = 0;

  std::vector<canfd_frame> rx_frames, tx_frames;
  std::vector<iovec> rx_iov, tx_iov;
  std::vector<mmsghdr> rx_msgs, tx_msgs;
  std::vector<CmsgSlot> rx_cmsg;

  ~Impl() {
    close_fd(sock);
    close_fd(netlink);
    close_fd(ctl);
    close_fd(epoll_fd);
  }

  void emit(const TransportEvent& event) {
    if (handler) handler(event);
  }

  void set_link(LinkState next, bool reopened) {
    if (next == link && !reopened) return;
    TransportEvent event;
    event.kind = TransportEvent::Kind::kLinkChanged;
    event.link_before = link;
    event.link_after = next;
    event.reopened = reopened;
    event.interface = options.interface;
    link = next;
    ++counters.link_transitions;
    emit(event);
  }

  void close_socket() {
    if (sock < 0) return;
    ::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, sock, nullptr);
    close_fd(sock);
    overflow_base += overflow_now;
    overflow_now = 0;
    bound_ifindex = 0;
  }

  ifreq request() const {
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, options.interface.data(), options.interface.size());
    return ifr;
  }

  // Index (0 when absent) and IFF_UP of the interface now.
  std::pair<int, bool> query_interface() const {
    ifreq ifr = request();
    if (::ioctl(ctl, SIOCGIFINDEX, &ifr) != 0) return {0, false};
    const int index = ifr.ifr_ifindex;
    ifr = request();
    if (::ioctl(ctl, SIOCGIFFLAGS, &ifr) != 0) return {0, false};
    return {index, (ifr.ifr_flags & IFF_UP) != 0};
  }

  // options.filters (or nothing, or everything when there are none) on socket `fd`.
  bool apply_filters(int fd) const {
    if (options.receive_nothing) return ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0) == 0;
    std::vector<can_filter> kernel(std::max<std::size_t>(options.filters.size(), 1));  // {0, 0}: every frame
    for (std::size_t i = 0; i < options.filters.size(); ++i) {
      const KernelCanFilter k = to_kernel_filter(options.filters[i]);
      kernel[i].can_id = k.can_id;
      kernel[i].can_mask = k.can_mask;
    }
    return ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, kernel.data(),
                        static_cast<socklen_t>(kernel.size() * sizeof(can_filter))) == 0;
  }

  Result<void, TransportError> open_socket(int ifindex) {
    const std::string_view name = options.interface;
    int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) return unexpected(system_error(TransportErrorCode::kSocket, name, "socket(PF_CAN)", errno));
    auto fail = [&](const char* what) {
      const int error = errno;
      ::close(fd);
      return unexpected(system_error(error == ENODEV ? TransportErrorCode::kNoSuchInterface : TransportErrorCode::kSocket,
                                     name, what, error));
    };
    ifreq ifr = request();
    if (::ioctl(fd, SIOCGIFMTU, &ifr) != 0) return fail("SIOCGIFMTU");
    mtu = ifr.ifr_mtu;
    fd_enabled = options.want_fd && mtu >= static_cast<int>(CANFD_MTU);
    const int one = 1;
    if (fd_enabled && ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) != 0)
      return fail("setsockopt(CAN_RAW_FD_FRAMES)");
    // Filters before bind, so that nothing unfiltered is queued in between.
    if (!apply_filters(fd)) return fail("setsockopt(CAN_RAW_FILTER)");
    if (options.receive_error_frames) {
      const can_err_mask_t mask = options.error_mask & CAN_ERR_MASK;
      if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) != 0)
        return fail("setsockopt(CAN_RAW_ERR_FILTER)");
    }
    const int loopback = options.loopback ? 1 : 0;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loopback, sizeof loopback) != 0)
      return fail("setsockopt(CAN_RAW_LOOPBACK)");
    const int own = options.receive_own_messages ? 1 : 0;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) != 0)
      return fail("setsockopt(CAN_RAW_RECV_OWN_MSGS)");
    if (options.receive_buffer_bytes > 0) {
      const int size = options.receive_buffer_bytes;
      if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &size, sizeof size) != 0 &&
          ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof size) != 0)
        return fail("setsockopt(SO_RCVBUF)");
    }
    if (options.send_buffer_bytes > 0) {
      const int size = options.send_buffer_bytes;
      if (::setsockopt(fd, SOL_SOCKET, SO_SNDBUFFORCE, &size, sizeof size) != 0 &&
          ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &size, sizeof size) != 0)
        return fail("setsockopt(SO_SNDBUF)");
    }
    if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0) return fail("setsockopt(SO_TIMESTAMPNS)");
    if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) != 0) return fail("setsockopt(SO_RXQ_OVFL)");
    sockaddr_can address{};
    address.can_family = AF_CAN;
    address.can_ifindex = ifindex;
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) return fail("bind");
    epoll_event event{};
    event.events = EPOLLIN;
    event.data.fd = fd;
    if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &event) != 0) return fail("epoll_ctl");
    sock = fd;
    bound_ifindex = ifindex;
    overflow_now = 0;
    return {};
  }

  void open_netlink() {
    if (netlink >= 0) return;
    int fd = ::socket(AF_NETLINK, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, NETLINK_ROUTE);
    if (fd < 0) return;  // poll_link() and the caller's timeouts still work
    sockaddr_nl address{};
    address.nl_family = AF_NETLINK;
    address.nl_groups = RTMGRP_LINK;
    epoll_event event{};
    event.events = EPOLLIN;
    event.data.fd = fd;
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0 ||
        ::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &event) != 0) {
      ::close(fd);
      return;
    }
    netlink = fd;
  }

  void close_netlink() {
    if (netlink < 0) return;
    ::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, netlink, nullptr);
    close_fd(netlink);
  }

  void drain_netlink() {
    if (netlink < 0) return;
    alignas(nlmsghdr) char buffer[8192];
    for (int i = 0; i < 256; ++i) {  // bounded; the state is re-read by ioctl afterwards anyway
      const ssize_t n = ::recv(netlink, buffer, sizeof buffer, MSG_DONTWAIT);
      if (n < 0 && errno == ENOBUFS) continue;  // overrun: messages lost, state re-read below
      if (n <= 0) break;
    }
  }

  // Reads the interface state and reconciles the socket with it; one event per transition.
  void check_link() {
    // Subscribe before reading, so that a change right after the read still wakes us.
    if (link != LinkState::kUp || sock < 0) open_netlink();
    drain_netlink();
    auto [index, up] = query_interface();
    if (index == 0) {
      close_socket();
      set_link(LinkState::kRemoved, false);
      open_netlink();
      return;
    }
    bool reopened = false;
    if (sock < 0 || index != bound_ifindex) {
      close_socket();
      if (!open_socket(index)) {  // vanished again in between, or out of resources: retry on next wake-up
        set_link(LinkState::kRemoved, false);
        open_netlink();
        return;
      }
      ++counters.reopens;
      reopened = true;
    }
    set_link(up ? LinkState::kUp : LinkState::kDown, reopened);
    if (up) {
      close_netlink();
    } else {
      open_netlink();
    }
  }

  // A socket error that means the link changed (ENETDOWN: down; ENODEV: removed).
  bool handle_link_error(int error) {
    if (error == ENETDOWN) {
      set_link(LinkState::kDown, false);
      check_link();
      return true;
    }
    if (error == ENODEV || error == ENXIO) {
      close_socket();
      set_link(LinkState::kRemoved, false);
      check_link();
      return true;
    }
    return false;
  }

  void prepare(std::size_t capacity) {
    rx_frames.assign(capacity, canfd_frame{});
    tx_frames.assign(capacity, canfd_frame{});
    rx_iov.assign(capacity, iovec{});
    tx_iov.assign(capacity, iovec{});
    rx_msgs.assign(capacity, mmsghdr{});
    tx_msgs.assign(capacity, mmsghdr{});
    rx_cmsg.assign(capacity, CmsgSlot{});
    for (std::size_t i = 0; i < capacity; ++i) {
      rx_iov[i] = {&rx_frames[i], sizeof(canfd_frame)};
      rx_msgs[i].msg_hdr.msg_iov = &rx_iov[i];
      rx_msgs[i].msg_hdr.msg_iovlen = 1;
      rx_msgs[i].msg_hdr.msg_control = rx_cmsg[i].bytes;
      tx_iov[i] = {&tx_frames[i], CAN_MTU};
      tx_msgs[i].msg_hdr.msg_iov = &tx_iov[i];
      tx_msgs[i].msg_hdr.msg_iovlen = 1;
    }
  }

  Result<std::size_t, TransportError> receive(std::span<Frame> out) {
    if (netlink >= 0) check_link();
    if (sock < 0 || out.empty()) return std::size_t{0};
    const std::size_t want = std::min(out.size(), rx_msgs.size());
    for (std::size_t i = 0; i < want; ++i) {
      rx_msgs[i].msg_hdr.msg_controllen = sizeof(CmsgSlot);
      rx_msgs[i].msg_hdr.msg_flags = 0;
      rx_msgs[i].msg_len = 0;
    }
    const int got = ::recvmmsg(sock, rx_msgs.data(), static_cast<unsigned>(want), MSG_DONTWAIT, nullptr);
    if (got < 0) {
      const int error = errno;
      if (error == EAGAIN || error == EWOULDBLOCK || error == EINTR) return std::size_t{0};
      if (handle_link_error(error)) return std::size_t{0};
      return unexpected(system_error(TransportErrorCode::kIo, options.interface, "recvmmsg", error));
    }
    if (link != LinkState::kUp) check_link();  // frames flow again: the link came back
    std::size_t delivered = 0;
    for (std::size_t i = 0; i < static_cast<std::size_t>(got); ++i) {
      const std::size_t bytes = rx_msgs[i].msg_len;
      if (bytes != CAN_MTU && bytes != CANFD_MTU) continue;
      Frame& frame = out[delivered];
      from_kernel(rx_frames[i], bytes, frame);
      frame.timestamp_ns = 0;
      msghdr& header = rx_msgs[i].msg_hdr;
      for (cmsghdr* c = CMSG_FIRSTHDR(&header); c != nullptr; c = CMSG_NXTHDR(&header, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec stamp{};
          std::memcpy(&stamp, CMSG_DATA(c), sizeof stamp);
          frame.timestamp_ns = static_cast<std::int64_t>(stamp.tv_sec) * 1'000'000'000 + stamp.tv_nsec;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t drops = 0;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          overflow_now = drops;
        }
      }
      if (frame.is_error()) {
        ++counters.error_frames;
        const BusStateChange change = apply_error_frame(bus, frame);
        if (change.changed()) {
          TransportEvent event;
          event.kind = TransportEvent::Kind::kBusStateChanged;
          event.bus = change;
          event.link_before = event.link_after = link;
          event.interface = options.interface;
          emit(event);
        }
        if (!options.deliver_error_frames) continue;
      }
      ++delivered;
    }
    counters.kernel_dropped = overflow_base + overflow_now;
    counters.received += delivered;
    return delivered;
  }

  Result<void, TransportError> validate(const Frame& frame) const {
    if (frame.is_fd() && !fd_enabled) {
      TransportError e{TransportErrorCode::kNotFd, 0, std::string(options.interface)};
      e.message += ": CAN FD frame on a classic CAN interface (MTU " + std::to_string(mtu) + ")";
      return unexpected(std::move(e));
    }
    const std::size_t max_length = frame.is_fd() ? kMaxFdLength : kMaxClassicLength;
    const std::uint32_t max_id = frame.extended || frame.is_error() ? kMaxExtendedId : kMaxStandardId;
    if (frame.length > max_length || frame.id > max_id || (frame.is_fd() && frame.is_rtr())) {
      TransportError e{TransportErrorCode::kInvalidFrame, 0, std::string(options.interface)};
      e.message += ": invalid frame (id, length or flags out of range)";
      return unexpected(std::move(e));
    }
    return {};
  }

  // `wait`: on ENOBUFS/EAGAIN retry within the budget, then drop and count the rest; else return
  // at the first refusal with the rest untouched (the caller's).
  Result<std::size_t, TransportError> send(std::span<const Frame> frames, bool wait) {
    for (const Frame& frame : frames) {
      auto valid = validate(frame);
      if (!valid) return unexpected(valid.error());
    }
    if (netlink >= 0) check_link();
    if (sock < 0 || link != LinkState::kUp) {
      counters.send_dropped += frames.size();
      return std::size_t{0};
    }
    std::size_t pos = 0;
    // The retry budget starts at the first refusal: a send that goes through reads no clock (a
    // syscall where there is no vDSO, as in User-Mode Linux).
    std::int64_t deadline = -1;
    const std::uint32_t min_backoff = std::max<std::uint32_t>(options.send_backoff_initial_us, 10);
    std::uint32_t& backoff = send_backoff_us;  // kept across calls: tracks how fast the queue drains
    backoff = std::clamp(backoff, min_backoff, kMaxBackoffUs);
    std::size_t filled_from = frames.size();  // first frame currently in tx_frames
    std::size_t filled_count = 0;
    while (pos < frames.size()) {
      const std::size_t chunk = std::min(frames.size() - pos, tx_msgs.size());
      if (filled_from != pos || filled_count != chunk) {
        for (std::size_t i = 0; i < chunk; ++i) {
          const Frame& frame = frames[pos + i];
          to_kernel(frame, tx_frames[i]);
          tx_iov[i].iov_len = frame.is_fd() ? CANFD_MTU : CAN_MTU;
        }
        filled_from = pos;
        filled_count = chunk;
      }
      const int sent = ::sendmmsg(sock, tx_msgs.data(), static_cast<unsigned>(chunk), MSG_DONTWAIT);
      if (sent > 0) {
        pos += static_cast<std::size_t>(sent);
        counters.sent += static_cast<std::uint64_t>(sent);
        // Progress: wait a little less next time, but keep near the rate the queue drains at.
        backoff = std::max(backoff / 2, min_backoff);
        continue;
      }
      const int error = sent < 0 ? errno : EAGAIN;
      if (error == EINTR) continue;
      if (error == ENOBUFS || error == EAGAIN || error == EWOULDBLOCK) {
        if (!wait) {
          ++counters.send_retries;  // the caller sends the rest again later
          return pos;
        }
        const std::int64_t now_us = monotonic_us();
        if (deadline < 0) deadline = now_us + options.send_retry_budget_us;
        const std::int64_t remaining = deadline - now_us;
        if (remaining <= 0) break;  // budget spent: the rest is dropped below
        ++counters.send_retries;
        if (error == ENOBUFS) {
          // The queue discipline refused the frame; POLLOUT would report writable at once, so wait.
          sleep_us(static_cast<std::uint32_t>(std::min<std::int64_t>(backoff, remaining)));
          backoff = std::min(backoff * 2, kMaxBackoffUs);
        } else {
          pollfd p{sock, POLLOUT, 0};
          ::poll(&p, 1, static_cast<int>(std::max<std::int64_t>(1, remaining / 1000)));
        }
        continue;
      }
      if (handle_link_error(error)) break;
      counters.send_dropped += frames.size() - pos;
      return unexpected(system_error(TransportErrorCode::kIo, options.interface, "sendmmsg", error));
    }
    counters.send_dropped += frames.size() - pos;
    return pos;
  }
};

Error to_error(const TransportError& error) {
  switch (error.code) {
    case TransportErrorCode::kBadOptions: return Error::usage(error.message);
    case TransportErrorCode::kNotFd:
    case TransportErrorCode::kInvalidFrame: return Error::bad_data(error.message);
    case TransportErrorCode::kNoSuchInterface:
    case TransportErrorCode::kSocket:
    case TransportErrorCode::kIo: return Error::io(error.message);
  }
  return Error::io(error.message);
}

Transport::Transport(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Transport::Transport(Transport&&) noexcept = default;
Transport& Transport::operator=(Transport&&) noexcept = default;
Transport::~Transport() = default;

Result<Transport, TransportError> Transport::open(const TransportOptions& options) {
  if (options.interface.empty() || options.interface.size() >= IFNAMSIZ)
    return unexpected(TransportError{TransportErrorCode::kBadOptions, 0,
                                     "'" + options.interface + "': interface name must have 1 to 15 characters"});
  if (options.batch_capacity == 0)
    return unexpected(TransportError{TransportErrorCode::kBadOptions, 0, options.interface + ": batch_capacity is 0"});
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->prepare(std::min(options.batch_capacity, kMaxBatchCapacity));
  impl->epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (impl->epoll_fd < 0)
    return unexpected(system_error(TransportErrorCode::kSocket, options.interface, "epoll_create1", errno));
  impl->ctl = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (impl->ctl < 0) return unexpected(system_error(TransportErrorCode::kSocket, options.interface, "socket(AF_UNIX)", errno));
  auto [index, up] = impl->query_interface();
  if (index == 0) {
    TransportError e{TransportErrorCode::kNoSuchInterface, ENODEV, options.interface};
    e.message += ": no such interface (is the CAN/vcan interface created?)";
    return unexpected(std::move(e));
  }
  auto opened = impl->open_socket(index);
  if (!opened) return unexpected(opened.error());
  impl->link = up ? LinkState::kUp : LinkState::kDown;
  if (!up) impl->open_netlink();
  return Transport(std::move(impl));
}

int Transport::fd() const { return impl_->epoll_fd; }

Result<std::size_t, TransportError> Transport::receive_batch(std::span<Frame> out) { return impl_->receive(out); }

Result<std::size_t, TransportError> Transport::receive_wait(std::span<Frame> out, int timeout_ms) {
  pollfd p{impl_->epoll_fd, POLLIN, 0};
  const int ready = ::poll(&p, 1, timeout_ms);
  if (ready < 0 && errno != EINTR)
    return unexpected(system_error(TransportErrorCode::kIo, impl_->options.interface, "poll", errno));
  if (ready <= 0) return std::size_t{0};
  return impl_->receive(out);
}

Result<std::size_t, TransportError> Transport::send_batch(std::span<const Frame> frames) {
  return impl_->send(frames, true);
}

Result<std::size_t, TransportError> Transport::send_without_waiting(std::span<const Frame> frames) {
  return impl_->send(frames, false);
}

Result<void, TransportError> Transport::set_filters(std::vector<CanFilter> filters) {
  impl_->options.filters = std::move(filters);
  if (impl_->sock >= 0 && !impl_->apply_filters(impl_->sock)) {
    return unexpected(system_error(TransportErrorCode::kSocket, impl_->options.interface, "setsockopt(CAN_RAW_FILTER)", errno));
  }
  return {};
}

LinkState Transport::poll_link() {
  impl_->check_link();
  return impl_->link;
}

void Transport::set_event_handler(TransportEventHandler handler) { impl_->handler = std::move(handler); }
LinkState Transport::link_state() const { return impl_->link; }
const BusStatus& Transport::bus_status() const { return impl_->bus; }
const TransportCounters& Transport::counters() const { return impl_->counters; }
bool Transport::fd_enabled() const { return impl_->fd_enabled; }
int Transport::mtu() const { return impl_->mtu; }
std::string_view Transport::interface() const { return impl_->options.interface; }
int Transport::socket_fd() const { return impl_->sock; }

int Transport::receive_buffer_bytes() const {
  int size = 0;
  socklen_t length = sizeof size;
  if (impl_->sock < 0 || ::getsockopt(impl_->sock, SOL_SOCKET, SO_RCVBUF, &size, &length) != 0) return 0;
  return size;
}

}  // namespace anglegw::protocol
