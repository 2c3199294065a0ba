// Frame type helpers and bus state decoding from error frames.

#include "anglegw/protocol/frame.hpp"

#include <gtest/gtest.h>

#include <type_traits>

#include "anglegw/protocol/bus_state.hpp"
#include "anglegw/protocol/transport.hpp"

namespace anglegw::protocol {
namespace {

static_assert(std::is_trivially_copyable_v<Frame>);

TEST(Frame, FlagsAndPayload) {
  Frame f;
  EXPECT_FALSE(f.is_fd());
  EXPECT_FALSE(f.is_rtr());
  EXPECT_FALSE(f.is_error());
  f.flags = kFlagFd | kFlagBrs;
  f.length = 12;
  f.data[11] = 7;
  EXPECT_TRUE(f.is_fd());
  EXPECT_EQ(f.payload().size(), 12u);
  EXPECT_EQ(f.payload()[11], 7);
  f.flags = kFlagRtr;
  EXPECT_TRUE(f.is_rtr());
  f.flags = kFlagError;
  EXPECT_TRUE(f.is_error());
}

TEST(Frame, KeysSeparateStandardAndExtended) {
  EXPECT_FALSE((FrameKey{0x100, false} == FrameKey{0x100, true}));
  EXPECT_TRUE((FrameKey{0x100, true} == FrameKey{0x100, true}));
}

TEST(Frame, FdLengths) {
  EXPECT_EQ(fd_length_for(0), 0);
  EXPECT_EQ(fd_length_for(8), 8);
  EXPECT_EQ(fd_length_for(9), 12);
  EXPECT_EQ(fd_length_for(13), 16);
  EXPECT_EQ(fd_length_for(33), 48);
  EXPECT_EQ(fd_length_for(64), 64);
  EXPECT_EQ(fd_length_for(100), 64);
}

Frame error_frame(std::uint32_t classes, std::uint8_t ctrl = 0) {
  Frame f;
  f.flags = kFlagError;
  f.id = classes;
  f.length = 8;
  f.data[1] = ctrl;
  f.timestamp_ns = 42;
  return f;
}

TEST(BusState, DecodesControllerStates) {
  BusStatus status;
  auto change = apply_error_frame(status, error_frame(kErrController, kCtrlTxWarning));
  EXPECT_EQ(change.before, BusState::kErrorActive);
  EXPECT_EQ(change.after, BusState::kErrorWarning);
  EXPECT_TRUE(change.changed());
  change = apply_error_frame(status, error_frame(kErrController, kCtrlRxPassive));
  EXPECT_EQ(change.after, BusState::kErrorPassive);
  change = apply_error_frame(status, error_frame(kErrBusOff));
  EXPECT_EQ(change.after, BusState::kBusOff);
  EXPECT_EQ(status.bus_off_count, 1u);
  change = apply_error_frame(status, error_frame(kErrBusOff));
  EXPECT_FALSE(change.changed());
  EXPECT_EQ(status.bus_off_count, 1u);
  change = apply_error_frame(status, error_frame(kErrRestarted));
  EXPECT_TRUE(change.restarted);
  EXPECT_EQ(change.after, BusState::kErrorActive);
  EXPECT_EQ(status.restarts, 1u);
  apply_error_frame(status, error_frame(kErrController, kCtrlRxWarning));
  change = apply_error_frame(status, error_frame(kErrController, kCtrlActive));
  EXPECT_EQ(change.after, BusState::kErrorActive);
  EXPECT_EQ(status.last_error_ns, 42);
}

TEST(BusState, OtherClassesKeepTheStateAndCountersAreRead) {
  BusStatus status;
  Frame f = error_frame(kErrProtocol | kErrCounters);
  f.data[6] = 100;
  f.data[7] = 5;
  const auto change = apply_error_frame(status, f);
  EXPECT_FALSE(change.changed());
  EXPECT_EQ(status.tx_error_count, 100);
  EXPECT_EQ(status.rx_error_count, 5);
  EXPECT_EQ(status.last_error_class, kErrProtocol | kErrCounters);
  Frame data_frame;
  data_frame.id = kErrBusOff;
  EXPECT_FALSE(apply_error_frame(status, data_frame).changed());
  EXPECT_EQ(status.state, BusState::kErrorActive);
}

TEST(BusState, Names) {
  EXPECT_EQ(to_string(BusState::kErrorActive), "error-active");
  EXPECT_EQ(to_string(BusState::kErrorWarning), "error-warning");
  EXPECT_EQ(to_string(BusState::kErrorPassive), "error-passive");
  EXPECT_EQ(to_string(BusState::kBusOff), "bus-off");
}

TEST(TransportEvent, Describe) {
  TransportEvent event;
  event.interface = "vcan0";
  event.link_before = LinkState::kUp;
  event.link_after = LinkState::kDown;
  std::array<char, 128> out{};
  std::size_t n = describe(event, out);
  EXPECT_EQ(std::string_view(out.data(), n), "vcan0: link down, waiting");
  event.kind = TransportEvent::Kind::kBusStateChanged;
  event.bus = {BusState::kErrorActive, BusState::kBusOff, false};
  n = describe(event, out);
  EXPECT_EQ(std::string_view(out.data(), n), "vcan0: bus error-active -> bus-off");
  std::array<char, 6> small{};
  n = describe(event, small);
  EXPECT_EQ(std::string_view(small.data(), n), "vcan0");
}

TEST(Transport, OpenRejectsBadNames) {
  TransportOptions options;
  auto empty = Transport::open(options);
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().code, TransportErrorCode::kBadOptions);
  options.interface = "a_name_longer_than_15";
  auto long_name = Transport::open(options);
  ASSERT_FALSE(long_name);
  EXPECT_EQ(long_name.error().code, TransportErrorCode::kBadOptions);
}

}  // namespace
}  // namespace anglegw::protocol
