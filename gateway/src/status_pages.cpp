#include "anglegw/gateway/status_pages.hpp"

#include <algorithm>
#include <span>


namespace anglegw::gateway {

using protocol::MessageSlot;
using protocol::Role;

namespace {

// Counters roll over modulo their signal's width (the DBC says so).
void write_rolling(const protocol::ResolvedRoles& roles, Role role, std::uint64_t value,
                   std::span<std::uint8_t> payload) noexcept {
  const auto& bound = roles.role(role);
  if (!bound.bound()) return;
  const auto* message = roles.message(bound.slot);
  const unsigned bits = message->message->signals[static_cast<std::size_t>(bound.signal)].length;
  const std::uint64_t mask = bits >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
  roles.write(role, static_cast<double>(value & mask), payload);
}

double as_value(CalibSource source) { return static_cast<double>(static_cast<int>(source)); }

}  // namespace

bool StatusPages::next_status(const protocol::ResolvedRoles& roles, const StatusReport& report,
                              protocol::Frame& frame) noexcept {
  if (!roles.prepare(MessageSlot::kGwStatus, frame)) return false;
  const auto payload = frame.payload();
  const int page = kStatusPageOrder[status_index_];
  status_index_ = (status_index_ + 1) % kStatusPageOrder.size();
  const protocol::E2eCounters& e2e = report.input_e2e;
  roles.write(Role::kStatusPage, static_cast<double>(page), payload);
  switch (page) {
    case 0:
      roles.write(Role::kStatusCalibSource, as_value(report.calib_source), payload);
      roles.write(Role::kBusState, static_cast<double>(static_cast<int>(report.bus_state)), payload);
      roles.write(Role::kOnlineQuality, std::clamp(report.online_quality * 100.0, 0.0, 100.0), payload);
      roles.write(Role::kStatusTemperature, report.temperature_c, payload);
      break;
    case 1:
      write_rolling(roles, Role::kRxFrames, report.received, payload);
      write_rolling(roles, Role::kTxFrames, report.sent, payload);
      break;
    case 2:
      write_rolling(roles, Role::kDroppedFrames, report.dropped, payload);
      write_rolling(roles, Role::kLostFrames, e2e.lost_frames, payload);
      break;
    case 3:
      write_rolling(roles, Role::kRejCrc, e2e.crc_error, payload);
      write_rolling(roles, Role::kRejLength, e2e.length_error, payload);
      write_rolling(roles, Role::kRejRepeated, e2e.repeated, payload);
      break;
    case 4:
      write_rolling(roles, Role::kResyncs, e2e.resync, payload);
      write_rolling(roles, Role::kSignalFaults, report.signal_faults, payload);
      write_rolling(roles, Role::kInputTimeouts, report.input_timeouts, payload);
      break;
    case 7:
      write_rolling(roles, Role::kSaturated, report.input_saturated, payload);
      write_rolling(roles, Role::kWithheld, report.withheld, payload);
      break;
    case 5:
      write_rolling(roles, Role::kUptime, static_cast<std::uint64_t>(std::max<std::int64_t>(report.uptime_s, 0)), payload);
      break;
    default:
      write_rolling(roles, Role::kStoreWrites, report.store_writes, payload);
      write_rolling(roles, Role::kStoreFailures, report.store_failures, payload);
      break;
  }
  return true;
}

bool StatusPages::params(const protocol::ResolvedRoles& roles, int page, const ParamsReport& report,
                         protocol::Frame& frame) noexcept {
  if (!roles.prepare(MessageSlot::kCalibParams, frame)) return false;
  const auto payload = frame.payload();
  const calib::SensorParams& p = report.params;
  roles.write(Role::kCalibPage, static_cast<double>(page), payload);
  roles.write(Role::kParamsCalibSource, as_value(report.calib_source), payload);
  switch (page) {
    case 0: roles.write(Role::kOffsetX, p.offset_x, payload); break;
    case 1: roles.write(Role::kOffsetY, p.offset_y, payload); break;
    case 2: roles.write(Role::kAmplitudeX, p.amplitude_x, payload); break;
    case 3: roles.write(Role::kAmplitudeY, p.amplitude_y, payload); break;
    case 4: roles.write(Role::kPhaseShift, p.phase_shift_deg(), payload); break;
    case 5: roles.write(Role::kZeroOffset, report.zero_offset_deg, payload); break;
    default: roles.write(Role::kSetTemperature, report.temperature_c, payload); break;
  }
  return true;
}

int StatusPages::next_params_page() noexcept {
  const int page = params_page_;
  params_page_ = (params_page_ + 1) % kParamsPages;
  return page;
}

}  // namespace anglegw::gateway
