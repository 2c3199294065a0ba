// SocketCAN transport on real vcan sockets: classic and FD traffic, filters, timestamps, error
// frames, floods with kernel drops, ENOBUFS back-pressure, and interfaces going down or away.

#include <poll.h>
#include <sys/resource.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <vector>

#include "anglegw/protocol/transport.hpp"
#include "vcan_support.hpp"

namespace anglegw::protocol {
namespace {

using test::shell;
using test::VcanTest;

Frame make_frame(std::uint32_t id, bool extended, std::uint8_t length, std::uint8_t seed, std::uint8_t flags = 0) {
  Frame f;
  f.id = id;
  f.extended = extended;
  f.length = length;
  f.flags = flags;
  if ((flags & kFlagRtr) == 0)
    for (std::size_t i = 0; i < length; ++i) f.data[i] = static_cast<std::uint8_t>(seed + i);
  return f;
}

void expect_same(const Frame& sent, const Frame& got) {
  EXPECT_EQ(got.id, sent.id);
  EXPECT_EQ(got.extended, sent.extended);
  EXPECT_EQ(got.flags, sent.flags);
  EXPECT_EQ(got.length, sent.length);
  EXPECT_TRUE(std::equal(sent.data.begin(), sent.data.begin() + sent.length, got.data.begin()))
      << "payload differs for id " << sent.id;
}

TransportOptions options_for(const char* iface) {
  TransportOptions options;
  options.interface = iface;
  return options;
}

TransportOptions sender_for(const char* iface) {
  TransportOptions options;
  options.interface = iface;
  options.receive_nothing = true;
  options.receive_error_frames = false;
  return options;
}

struct EventLog {
  std::vector<TransportEvent> events;
  TransportEventHandler handler() {
    return [this](const TransportEvent& e) { events.push_back(e); };
  }
  [[nodiscard]] std::vector<LinkState> link_states() const {
    std::vector<LinkState> states;
    for (const auto& e : events)
      if (e.kind == TransportEvent::Kind::kLinkChanged) states.push_back(e.link_after);
    return states;
  }
};

class TransportVcan : public VcanTest {};

TEST_F(TransportVcan, ClassicSendReceiveOnClassicMtu) {
  ASSERT_EQ(shell("ip link set vcan1 down && ip link set vcan1 mtu 16 && ip link set vcan1 up"), 0);
  Transport rx = open_or_fail(options_for("vcan1"));
  Transport tx = open_or_fail(sender_for("vcan1"));
  EXPECT_EQ(rx.mtu(), 16);
  EXPECT_FALSE(rx.fd_enabled());
  EXPECT_EQ(rx.link_state(), LinkState::kUp);
  const std::vector<Frame> frames{
      make_frame(0x123, false, 8, 1),       make_frame(0x7FF, false, 0, 0),
      make_frame(0x1ABCDEF0, true, 5, 9),   make_frame(0x100, false, 3, 0, kFlagRtr),
      make_frame(0x0, true, 1, 0xFE),
  };
  auto sent = tx.send_batch(frames);
  ASSERT_TRUE(sent) << sent.error().message;
  EXPECT_EQ(*sent, frames.size());
  const auto got = receive_n(rx, frames.size());
  ASSERT_EQ(got.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) expect_same(frames[i], got[i]);
  EXPECT_EQ(rx.counters().received, frames.size());
  EXPECT_EQ(tx.counters().sent, frames.size());

  Frame fd = make_frame(0x10, false, 12, 0, kFlagFd);
  auto rejected = tx.send(fd);
  ASSERT_FALSE(rejected);
  EXPECT_EQ(rejected.error().code, TransportErrorCode::kNotFd);
}

TEST_F(TransportVcan, FdSendReceive) {
  Transport rx = open_or_fail(options_for("vcan0"));
  Transport tx = open_or_fail(sender_for("vcan0"));
  EXPECT_EQ(rx.mtu(), 72);
  ASSERT_TRUE(rx.fd_enabled());
  const std::vector<Frame> frames{
      make_frame(0x123, false, 64, 3, kFlagFd | kFlagBrs),
      make_frame(0x1FFFFFFF, true, 12, 7, kFlagFd | kFlagBrs | kFlagEsi),
      make_frame(0x321, false, 8, 5),  // classic on an FD socket
      make_frame(0x42, false, 0, 0, kFlagFd),
      make_frame(0x43, false, 48, 11, kFlagFd | kFlagEsi),
  };
  auto sent = tx.send_batch(frames);
  ASSERT_TRUE(sent) << sent.error().message;
  EXPECT_EQ(*sent, frames.size());
  const auto got = receive_n(rx, frames.size());
  ASSERT_EQ(got.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) expect_same(frames[i], got[i]);

  // A socket that does not want FD stays classic on an FD interface and sees no FD frames.
  TransportOptions classic = options_for("vcan0");
  classic.want_fd = false;
  Transport classic_rx = open_or_fail(classic);
  EXPECT_FALSE(classic_rx.fd_enabled());
  ASSERT_TRUE(tx.send_batch(frames));
  const auto classic_got = receive_n(classic_rx, 1);
  ASSERT_EQ(classic_got.size(), 1u);
  expect_same(frames[2], classic_got[0]);
}

TEST_F(TransportVcan, FiltersPassOnlyConfiguredIdsKeepingStandardAndExtendedApart) {
  TransportOptions options = options_for("vcan0");
  options.filters = {CanFilter::standard(0x100), CanFilter::extended_id(0x200),
                     CanFilter::standard_masked(0x300, 0x7F0)};
  Transport rx = open_or_fail(options);
  Transport tx = open_or_fail(sender_for("vcan0"));
  const std::vector<Frame> traffic{
      make_frame(0x100, true, 1, 1),   // extended 0x100: filtered out
      make_frame(0x100, false, 1, 2),  // standard 0x100: passes
      make_frame(0x200, false, 1, 3),  // standard 0x200: filtered out
      make_frame(0x200, true, 1, 4),   // extended 0x200: passes
      make_frame(0x101, false, 1, 5),  // filtered out
      make_frame(0x30F, false, 1, 6),  // range: passes
      make_frame(0x30F, true, 1, 7),   // extended in the range's ids: filtered out
      make_frame(0x310, false, 1, 8),  // filtered out
      make_frame(0x100, false, 1, 9),  // marker: passes, arrives last
  };
  ASSERT_EQ(tx.send_batch(traffic).value_or(0), traffic.size());
  const auto got = receive_n(rx, 4);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0].data[0], 2);
  EXPECT_FALSE(got[0].extended);
  EXPECT_EQ(got[1].data[0], 4);
  EXPECT_TRUE(got[1].extended);
  EXPECT_EQ(got[2].data[0], 6);
  EXPECT_EQ(got[3].data[0], 9);  // nothing unfiltered arrived between them
  std::array<Frame, 8> more{};
  EXPECT_EQ(rx.receive_batch(more).value_or(99), 0u);
}

TEST_F(TransportVcan, ReceiveNothingAndOwnMessages) {
  TransportOptions own = options_for("vcan0");
  own.receive_own_messages = true;
  Transport echo = open_or_fail(own);
  Transport silent = open_or_fail(sender_for("vcan0"));
  ASSERT_EQ(echo.send(make_frame(0x55, false, 2, 1)).value_or(0), 1u);
  ASSERT_EQ(silent.send(make_frame(0x56, false, 2, 1)).value_or(0), 1u);
  const auto got = receive_n(echo, 2);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].id, 0x55u);
  EXPECT_EQ(got[1].id, 0x56u);
  std::array<Frame, 4> none{};
  EXPECT_EQ(silent.receive_batch(none).value_or(99), 0u);
}

TEST_F(TransportVcan, KernelTimestampsArePresentAndMonotonic) {
  Transport rx = open_or_fail(options_for("vcan0"));
  Transport tx = open_or_fail(sender_for("vcan0"));
  const std::int64_t before = test::realtime_ns();
  std::vector<Frame> frames;
  for (std::uint32_t i = 0; i < 200; ++i) frames.push_back(make_frame(0x200 + (i % 16), false, 8, static_cast<std::uint8_t>(i)));
  for (std::size_t i = 0; i < frames.size(); i += 20) {
    ASSERT_EQ(tx.send_batch(std::span<const Frame>(frames).subspan(i, 20)).value_or(0), 20u);
  }
  const auto got = receive_n(rx, frames.size());
  const std::int64_t after = test::realtime_ns();
  ASSERT_EQ(got.size(), frames.size());
  std::int64_t previous = 0;
  for (const Frame& f : got) {
    ASSERT_NE(f.timestamp_ns, 0) << "no SO_TIMESTAMPNS control message";
    EXPECT_GE(f.timestamp_ns, previous);
    EXPECT_GE(f.timestamp_ns, before - 1'000'000'000);  // wall clock, loosely
    EXPECT_LE(f.timestamp_ns, after + 1'000'000'000);
    previous = f.timestamp_ns;
  }
  EXPECT_GT(got.back().timestamp_ns, got.front().timestamp_ns);
}

// vcan loops back whatever a raw socket writes, and af_can delivers a frame with CAN_ERR_FLAG in
// its id to the sockets whose CAN_RAW_ERR_FILTER mask has one of its class bits (can_rcv_filter's
// error path), not to id filters. So a second raw socket writing error frames to vcan0 stands in
// for a CAN controller driver reporting state changes.
TEST_F(TransportVcan, InjectedErrorFramesAreDecodedIntoBusState) {
  TransportOptions options = options_for("vcan0");
  options.filters = {CanFilter::standard(0x7FF)};  // id filters do not hide error frames
  Transport rx = open_or_fail(options);
  EventLog log;
  rx.set_event_handler(log.handler());
  TransportOptions no_errors = options_for("vcan0");
  no_errors.receive_error_frames = false;
  Transport deaf = open_or_fail(no_errors);
  Transport injector = open_or_fail(sender_for("vcan0"));

  auto error_frame = [](std::uint32_t classes, std::uint8_t ctrl) {
    Frame f;
    f.flags = kFlagError;
    f.id = classes;
    f.length = 8;
    f.data[1] = ctrl;
    return f;
  };
  const std::vector<Frame> sequence{
      error_frame(kErrController, kCtrlTxWarning),
      error_frame(kErrController | kErrCounters, kCtrlTxPassive),
      error_frame(kErrBusOff, 0),
      error_frame(kErrRestarted, 0),
      error_frame(kErrProtocol, 0),  // a bus error: counted, state unchanged
  };
  auto sent = injector.send_batch(sequence);
  ASSERT_TRUE(sent) << sent.error().message;
  ASSERT_EQ(*sent, sequence.size());
  const auto got = receive_n(rx, sequence.size());
  ASSERT_EQ(got.size(), sequence.size()) << "error frames written to vcan0 did not come back";
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_TRUE(got[i].is_error());
    EXPECT_EQ(got[i].id, sequence[i].id);
  }
  EXPECT_EQ(rx.counters().error_frames, sequence.size());
  EXPECT_EQ(rx.bus_status().state, BusState::kErrorActive);
  EXPECT_EQ(rx.bus_status().restarts, 1u);
  EXPECT_EQ(rx.bus_status().bus_off_count, 1u);
  ASSERT_EQ(log.events.size(), 4u);
  EXPECT_EQ(log.events[0].bus.after, BusState::kErrorWarning);
  EXPECT_EQ(log.events[1].bus.after, BusState::kErrorPassive);
  EXPECT_EQ(log.events[2].bus.after, BusState::kBusOff);
  EXPECT_TRUE(log.events[3].bus.restarted);
  EXPECT_EQ(log.events[3].bus.after, BusState::kErrorActive);

  std::array<Frame, 8> none{};
  EXPECT_EQ(deaf.receive_batch(none).value_or(99), 0u) << "error frames reached a socket that did not subscribe";

  // Decoded but not delivered.
  TransportOptions quiet = options_for("vcan0");
  quiet.deliver_error_frames = false;
  Transport quiet_rx = open_or_fail(quiet);
  ASSERT_EQ(injector.send(error_frame(kErrBusOff, 0)).value_or(0), 1u);
  ASSERT_EQ(injector.send(make_frame(0x7FF, false, 1, 1)).value_or(0), 1u);
  const auto quiet_got = receive_n(quiet_rx, 1);
  ASSERT_EQ(quiet_got.size(), 1u);
  EXPECT_FALSE(quiet_got[0].is_error());
  EXPECT_EQ(quiet_rx.bus_status().state, BusState::kBusOff);
}

TEST_F(TransportVcan, FloodOf100kFramesDropCounterMatchesLoss) {
  TransportOptions options = options_for("vcan0");
  options.receive_buffer_bytes = 4096;  // a few frames: the flood must overflow it
  Transport rx = open_or_fail(options);
  Transport tx = open_or_fail(sender_for("vcan0"));
  constexpr std::size_t kFrames = 100'000;
  std::array<Frame, 64> batch{};
  for (std::size_t i = 0; i < batch.size(); ++i) batch[i] = make_frame(0x123, false, 8, static_cast<std::uint8_t>(i));
  std::array<Frame, 16> in{};
  std::uint64_t received = 0;
  std::size_t sent_total = 0;
  while (sent_total < kFrames) {
    const std::size_t n = std::min(batch.size(), kFrames - sent_total);
    auto sent = tx.send_batch(std::span<const Frame>(batch.data(), n));
    ASSERT_TRUE(sent) << sent.error().message;
    sent_total += *sent;
    ASSERT_EQ(*sent, n) << "sender dropped frames (vcan has no queue: should not happen)";
    auto got = rx.receive_batch(in);  // read less than we send: the receive queue overflows
    ASSERT_TRUE(got) << got.error().message;
    received += *got;
  }
  for (;;) {
    auto got = rx.receive_batch(in);
    ASSERT_TRUE(got);
    if (*got == 0) break;
    received += *got;
  }
  // SO_RXQ_OVFL travels with each received frame: one more frame brings the final count.
  ASSERT_EQ(tx.send(make_frame(0x7FF, false, 0, 0)).value_or(0), 1u);
  const auto marker = receive_n(rx, 1);
  ASSERT_EQ(marker.size(), 1u);
  EXPECT_EQ(marker[0].id, 0x7FFu);
  received += 1;
  const std::uint64_t dropped = rx.counters().kernel_dropped;
  std::printf("flood: %zu sent, %llu received, %llu dropped by the kernel (SO_RCVBUF %d)\n", sent_total + 1,
              static_cast<unsigned long long>(received), static_cast<unsigned long long>(dropped),
              rx.receive_buffer_bytes());
  EXPECT_GT(dropped, 0u) << "the flood did not overflow the receive queue";
  EXPECT_GT(received, 1u);
  EXPECT_EQ(received + dropped, sent_total + 1);
  EXPECT_EQ(rx.counters().received, received);
}

double cpu_seconds() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) / 1e6;
}

TEST_F(TransportVcan, EnobufsBackPressureRetriesThenCountsDropsWithoutSpinning) {
  // vcan has no queue of its own; a token bucket in front of it refuses frames with ENOBUFS.
  will_use_tc();
  ASSERT_EQ(shell("tc qdisc add dev vcan0 root tbf rate 100kbit burst 1000 latency 5ms"), 0);
  TransportOptions rx_options = options_for("vcan0");
  rx_options.receive_buffer_bytes = 8 << 20;
  Transport rx = open_or_fail(rx_options);
  TransportOptions tx_options = sender_for("vcan0");
  tx_options.send_retry_budget_us = 20'000;
  Transport tx = open_or_fail(tx_options);
  constexpr std::size_t kFrames = 3000;
  std::array<Frame, 64> batch{};
  for (std::size_t i = 0; i < batch.size(); ++i) batch[i] = make_frame(0x321, false, 8, static_cast<std::uint8_t>(i));
  const double cpu_before = cpu_seconds();
  const auto wall_before = std::chrono::steady_clock::now();
  std::size_t accepted = 0;
  std::size_t calls = 0;
  for (std::size_t done = 0; done < kFrames; done += batch.size(), ++calls) {
    const std::size_t n = std::min(batch.size(), kFrames - done);
    auto sent = tx.send_batch(std::span<const Frame>(batch.data(), n));
    ASSERT_TRUE(sent) << sent.error().message;
    accepted += *sent;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_before).count();
  const double cpu = cpu_seconds() - cpu_before;
  const auto& c = tx.counters();
  std::printf("tbf: %zu frames, %llu sent, %llu dropped, %llu retries, cpu %.3f s / wall %.3f s\n", kFrames,
              static_cast<unsigned long long>(c.sent), static_cast<unsigned long long>(c.send_dropped),
              static_cast<unsigned long long>(c.send_retries), cpu, wall);
  EXPECT_EQ(c.sent, accepted);
  EXPECT_EQ(c.sent + c.send_dropped, kFrames);
  EXPECT_GT(c.send_retries, 0u) << "no ENOBUFS seen: the qdisc did not push back";
  EXPECT_GT(c.send_dropped, 0u);
  EXPECT_GT(c.sent, 0u);
  // Retries wait (doubling backoff within the 20 ms budget) instead of spinning: a spin would retry
  // thousands of times per call. Counted, not timed: UML's CPU time under load says nothing.
  EXPECT_LE(c.send_retries, 20u * calls) << calls << " send_batch calls";
  // Every frame the kernel accepted reached the receiver, none twice.
  const auto got = receive_n(rx, accepted, 5000);
  EXPECT_EQ(got.size(), accepted);
  EXPECT_EQ(rx.counters().kernel_dropped, 0u);
}

// The event loop's send: what the qdisc refuses stays the caller's (neither waited for nor
// dropped), and a later call sends it; every frame arrives exactly once, in order.
TEST_F(TransportVcan, SendWithoutWaitingLeavesTheRefusedFramesToTheCaller) {
  will_use_tc();
  ASSERT_EQ(shell("tc qdisc add dev vcan0 root tbf rate 100kbit burst 1000 latency 5ms"), 0);
  TransportOptions rx_options = options_for("vcan0");
  rx_options.receive_buffer_bytes = 8 << 20;
  Transport rx = open_or_fail(rx_options);
  Transport tx = open_or_fail(sender_for("vcan0"));
  constexpr std::size_t kFrames = 600;
  std::vector<Frame> frames;
  for (std::size_t i = 0; i < kFrames; ++i) frames.push_back(make_frame(0x322, false, 8, static_cast<std::uint8_t>(i)));
  std::size_t next = 0, calls = 0, short_calls = 0;
  while (next < kFrames && calls < 100'000) {
    auto sent = tx.send_without_waiting(std::span<const Frame>(frames).subspan(next));
    ASSERT_TRUE(sent) << sent.error().message;
    if (next + *sent < kFrames) ++short_calls;
    next += *sent;
    ++calls;
    if (*sent == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // the test's own pause
  }
  const auto& c = tx.counters();
  std::printf("send_without_waiting: %zu calls, %zu refused part of the batch, %llu retries counted\n", calls,
              short_calls, static_cast<unsigned long long>(c.send_retries));
  ASSERT_EQ(next, kFrames) << "all sent, eventually";
  EXPECT_GT(short_calls, 0u) << "the qdisc pushed back";
  EXPECT_EQ(c.send_dropped, 0u) << "nothing dropped: the refused frames were the caller's";
  EXPECT_EQ(c.sent, kFrames);
  const auto got = receive_n(rx, kFrames, 5000);
  ASSERT_EQ(got.size(), kFrames);
  for (std::size_t i = 0; i < kFrames; ++i) ASSERT_EQ(got[i].data[0], static_cast<std::uint8_t>(i)) << "frame " << i;
}

TEST_F(TransportVcan, LinkDownThenUpIsSurvivedWithoutReopening) {
  Transport rx = open_or_fail(options_for("vcan0"));
  Transport tx = open_or_fail(sender_for("vcan0"));
  EventLog rx_log, tx_log;
  rx.set_event_handler(rx_log.handler());
  tx.set_event_handler(tx_log.handler());
  ASSERT_EQ(tx.send(make_frame(0x10, false, 1, 1)).value_or(0), 1u);
  ASSERT_EQ(receive_n(rx, 1).size(), 1u);

  ASSERT_EQ(shell("ip link set vcan0 down"), 0);
  ASSERT_TRUE(receive_n(rx, 1, 300).empty());
  EXPECT_EQ(rx.link_state(), LinkState::kDown);
  EXPECT_EQ(tx.send(make_frame(0x11, false, 1, 2)).value_or(99), 0u);  // dropped, counted
  EXPECT_EQ(tx.link_state(), LinkState::kDown);
  EXPECT_EQ(tx.counters().send_dropped, 1u);
  // While down, fd() does not stay readable (no busy loop for an epoll caller).
  int wakeups = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  std::array<Frame, 8> buffer{};
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{rx.fd(), POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      ++wakeups;
      ASSERT_TRUE(rx.receive_batch(buffer));
    }
  }
  EXPECT_LE(wakeups, 2);

  ASSERT_EQ(shell("ip link set vcan0 up"), 0);
  ASSERT_TRUE(test::wait_until(
      [&] {
        (void)rx.receive_wait(buffer, 20);
        return rx.link_state() == LinkState::kUp;
      },
      std::chrono::milliseconds(2000)))
      << "receiver did not notice the link coming back";
  ASSERT_EQ(tx.send(make_frame(0x12, false, 1, 3)).value_or(0), 1u);
  const auto got = receive_n(rx, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 0x12u);
  EXPECT_EQ(rx_log.link_states(), (std::vector<LinkState>{LinkState::kDown, LinkState::kUp}));
  EXPECT_EQ(tx_log.link_states(), (std::vector<LinkState>{LinkState::kDown, LinkState::kUp}));
  EXPECT_EQ(rx.counters().reopens, 0u);
}

TEST_F(TransportVcan, InterfaceDeletedAndRecreatedIsSurvived) {
  Transport rx = open_or_fail(options_for("vcan0"));
  Transport tx = open_or_fail(sender_for("vcan0"));
  EventLog rx_log;
  rx.set_event_handler(rx_log.handler());
  const int epoll_fd = rx.fd();
  ASSERT_EQ(tx.send(make_frame(0x20, false, 1, 1)).value_or(0), 1u);
  ASSERT_EQ(receive_n(rx, 1).size(), 1u);

  ASSERT_EQ(shell("ip link del vcan0"), 0);
  ASSERT_TRUE(receive_n(rx, 1, 300).empty());
  EXPECT_EQ(rx.link_state(), LinkState::kRemoved);
  EXPECT_EQ(rx.socket_fd(), -1);
  EXPECT_EQ(tx.send(make_frame(0x21, false, 1, 2)).value_or(99), 0u);
  EXPECT_EQ(tx.link_state(), LinkState::kRemoved);

  ASSERT_EQ(shell("ip link add dev vcan0 type vcan && ip link set vcan0 up"), 0);
  std::array<Frame, 8> buffer{};
  ASSERT_TRUE(test::wait_until(
      [&] {
        (void)rx.receive_wait(buffer, 20);
        return rx.link_state() == LinkState::kUp;
      },
      std::chrono::milliseconds(2000)))
      << "receiver did not reopen on the re-created interface";
  EXPECT_EQ(rx.fd(), epoll_fd) << "fd() must stay the same for epoll users";
  EXPECT_GE(rx.counters().reopens, 1u);
  ASSERT_EQ(tx.poll_link(), LinkState::kUp);
  ASSERT_EQ(tx.send(make_frame(0x22, false, 1, 3)).value_or(0), 1u);
  const auto got = receive_n(rx, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 0x22u);
  const auto states = rx_log.link_states();
  ASSERT_GE(states.size(), 2u);
  EXPECT_EQ(states.front(), LinkState::kRemoved);
  EXPECT_EQ(states.back(), LinkState::kUp);
  EXPECT_LE(states.size(), 3u);  // removed, [down (re-created)], up
}

TEST_F(TransportVcan, OpenFailsClearlyForMissingInterface) {
  auto missing = Transport::open(options_for("vcan9"));
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, TransportErrorCode::kNoSuchInterface);
  EXPECT_NE(missing.error().message.find("vcan9"), std::string::npos);
}

TEST_F(TransportVcan, OpenOnDownInterfaceWaitsForUp) {
  ASSERT_EQ(shell("ip link set vcan1 down"), 0);
  Transport rx = open_or_fail(options_for("vcan1"));
  EXPECT_EQ(rx.link_state(), LinkState::kDown);
  ASSERT_EQ(shell("ip link set vcan1 up"), 0);
  std::array<Frame, 4> buffer{};
  ASSERT_TRUE(test::wait_until(
      [&] {
        (void)rx.receive_wait(buffer, 20);
        return rx.link_state() == LinkState::kUp;
      },
      std::chrono::milliseconds(2000)));
  Transport tx = open_or_fail(sender_for("vcan1"));
  ASSERT_EQ(tx.send(make_frame(0x30, false, 1, 1)).value_or(0), 1u);
  EXPECT_EQ(receive_n(rx, 1).size(), 1u);
}

}  // namespace
}  // namespace anglegw::protocol
