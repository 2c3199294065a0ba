#pragma once
// RAII SocketCAN raw transport: filters, CAN FD, kernel timestamps, batched non-blocking I/O,
// kernel drop counter, bus state from error frames, and surviving interface down / removal.
//
// Event-loop use: add fd() to your epoll set (EPOLLIN) once; whenever it is readable call
// receive_batch() until it returns 0. fd() stays the same for the Transport's lifetime, even when
// the interface goes down, is deleted and re-created, and the socket behind it is reopened:
// it is an internal epoll instance over the CAN socket and (while the link is not up) an rtnetlink
// socket. Link and bus-state transitions are reported once each through the event handler.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/bus_state.hpp"
#include "anglegw/protocol/can_filter.hpp"
#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

struct TransportOptions {
  std::string interface;              // e.g. "vcan0" (at most 15 characters)
  std::vector<CanFilter> filters;     // empty: receive every frame; set before bind
  bool receive_nothing = false;       // send-only socket (an empty kernel filter list)
  bool want_fd = true;                // use CAN FD when the interface MTU allows it
  bool receive_error_frames = true;   // subscribe error frames (CAN_RAW_ERR_FILTER)
  std::uint32_t error_mask = kErrAllClasses;
  bool deliver_error_frames = true;   // also return error frames from receive_batch (else only decoded)
  int receive_buffer_bytes = 0;       // SO_RCVBUF (SO_RCVBUFFORCE when permitted); 0: kernel default
  int send_buffer_bytes = 0;          // SO_SNDBUF; 0: kernel default
  bool loopback = true;               // CAN_RAW_LOOPBACK: other local sockets see what we send
  bool receive_own_messages = false;  // CAN_RAW_RECV_OWN_MSGS
  std::size_t batch_capacity = 64;    // frames per recvmmsg/sendmmsg call (buffers preallocated)
  // ENOBUFS / EAGAIN on send: wait (poll POLLOUT, then sleeps doubling from send_backoff_initial_us)
  // for at most send_retry_budget_us per send_batch call (counted from the first refusal), then drop
  // and count the rest of the batch.
  std::uint32_t send_retry_budget_us = 20'000;
  std::uint32_t send_backoff_initial_us = 100;
};

enum class TransportErrorCode : std::uint8_t {
  kBadOptions,       // empty or too long interface name, zero batch capacity, ...
  kNoSuchInterface,  // open(): the interface does not exist
  kSocket,           // socket()/setsockopt()/bind()/epoll failed
  kNotFd,            // an FD frame was given to a classic-CAN transport
  kInvalidFrame,     // length or id out of range
  kIo,               // an unexpected recvmmsg/sendmmsg error
};

struct TransportError {
  TransportErrorCode code = TransportErrorCode::kIo;
  int errno_value = 0;       // 0 when not from a system call
  std::string message;       // "vcan0: bind: No such device" (built on error paths only)
};
// The project's error: kUsage for bad options (an invalid interface name), kBadData for a frame
// that cannot be sent, kIo for what the system refused.
[[nodiscard]] Error to_error(const TransportError& error);

enum class LinkState : std::uint8_t {
  kUp,
  kDown,     // interface exists but is administratively down (ENETDOWN)
  kRemoved,  // interface does not exist (ENODEV); reopened when it appears again
};

[[nodiscard]] std::string_view to_string(LinkState state);

struct TransportEvent {
  enum class Kind : std::uint8_t {
    kLinkChanged,      // link_before -> link_after
    kBusStateChanged,  // bus_before -> bus_after (or a restart)
  };
  Kind kind = Kind::kLinkChanged;
  LinkState link_before = LinkState::kUp;
  LinkState link_after = LinkState::kUp;
  bool reopened = false;   // the socket was recreated (interface re-created with a new index)
  BusStateChange bus{};
  std::string_view interface;  // valid during the callback
};

// Called once per transition, from inside receive_batch() / send_batch() / poll_link().
using TransportEventHandler = std::function<void(const TransportEvent&)>;

// One-line human description of an event ("vcan0: link down", "vcan0: bus error-passive").
// Writes into `out`, returns the length written (truncated to out.size()).
std::size_t describe(const TransportEvent& event, std::span<char> out);

struct TransportCounters {
  std::uint64_t received = 0;         // frames returned (including error frames)
  std::uint64_t sent = 0;             // frames the kernel accepted
  std::uint64_t send_dropped = 0;     // frames given up after the retry budget or while link not up
  std::uint64_t send_retries = 0;     // ENOBUFS/EAGAIN: waits (send_batch) or refusals to send again later
  std::uint64_t kernel_dropped = 0;   // receive-queue overflows reported by SO_RXQ_OVFL (all sockets opened)
  std::uint64_t error_frames = 0;     // error frames received
  std::uint64_t link_transitions = 0; // link state changes
  std::uint64_t reopens = 0;          // sockets recreated after the interface came back
  friend bool operator==(const TransportCounters&, const TransportCounters&) = default;
};

class Transport {
 public:
  [[nodiscard]] static Result<Transport, TransportError> open(const TransportOptions& options);

  Transport(Transport&&) noexcept;
  Transport& operator=(Transport&&) noexcept;
  Transport(const Transport&) = delete;
  Transport& operator=(const Transport&) = delete;
  ~Transport();

  // Pollable (EPOLLIN), stable for the lifetime of the Transport.
  [[nodiscard]] int fd() const;

  // Non-blocking: fills `out` with up to out.size() frames already queued (0 when none, or while
  // the link is not up). Handles link transitions as a side effect; never blocks.
  [[nodiscard]] Result<std::size_t, TransportError> receive_batch(std::span<Frame> out);

  // Waits up to timeout_ms (-1: forever) for fd() to become readable, then receive_batch().
  [[nodiscard]] Result<std::size_t, TransportError> receive_wait(std::span<Frame> out, int timeout_ms);

  // Sends frames in order; returns how many the kernel accepted. The rest (send_batch().value()
  // < frames.size()) were dropped and counted: after the retry budget on ENOBUFS, or because the
  // link is not up. Frames are validated first; an invalid one fails the call with nothing sent.
  [[nodiscard]] Result<std::size_t, TransportError> send_batch(std::span<const Frame> frames);
  [[nodiscard]] Result<std::size_t, TransportError> send(const Frame& frame) { return send_batch({&frame, 1}); }
  // For an event loop: sends what the kernel takes now and never waits. Returns how many were
  // accepted; on ENOBUFS/EAGAIN the rest stay the caller's (not counted), to send later. While the
  // link is not up they are dropped and counted, as by send_batch() (link_state() says so).
  [[nodiscard]] Result<std::size_t, TransportError> send_without_waiting(std::span<const Frame> frames);
  // Replaces the receive filters (TransportOptions::filters), now and for every reopen.
  [[nodiscard]] Result<void, TransportError> set_filters(std::vector<CanFilter> filters);

  // Re-checks the link now (also done inside receive_batch when fd() signals); returns the state.
  LinkState poll_link();

  void set_event_handler(TransportEventHandler handler);

  [[nodiscard]] LinkState link_state() const;
  [[nodiscard]] const BusStatus& bus_status() const;
  [[nodiscard]] const TransportCounters& counters() const;
  [[nodiscard]] bool fd_enabled() const;  // CAN FD frames can be sent and received
  [[nodiscard]] int mtu() const;          // interface MTU at the last (re)open: 16 classic, 72 FD
  [[nodiscard]] std::string_view interface() const;
  [[nodiscard]] int socket_fd() const;    // the raw CAN socket now (-1 while removed); changes on reopen
  [[nodiscard]] int receive_buffer_bytes() const;  // SO_RCVBUF as the kernel reports it

  struct Impl;

 private:
  explicit Transport(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anglegw::protocol
