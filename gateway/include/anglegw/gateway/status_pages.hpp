#pragma once
// GW_STATUS and CALIB_PARAMS, the multiplexed status frames: which page comes next, and what each
// page carries. The pipeline seals and sends them (its cyclic schedule says when).

#include <cstdint>

#include "anglegw/calib/model.hpp"
#include "anglegw/gateway/pipeline_values.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::gateway {

// What GW_STATUS reports, page by page.
struct StatusReport {
  CalibSource calib_source = CalibSource::kNone;
  BusStateValue bus_state = BusStateValue::kErrorActive;
  double online_quality = 0.0;  // 0-1
  double temperature_c = 0.0;
  std::uint64_t received = 0, sent = 0, dropped = 0, signal_faults = 0, input_timeouts = 0, input_saturated = 0, withheld = 0;
  protocol::E2eCounters input_e2e{};
  std::int64_t uptime_s = 0;
  std::uint64_t store_writes = 0, store_failures = 0;
};

// What CALIB_PARAMS reports.
struct ParamsReport {
  CalibSource calib_source = CalibSource::kNone;
  calib::SensorParams params{};
  double zero_offset_deg = 0.0;
  double temperature_c = 0.0;
};

class StatusPages {
 public:
  // The next GW_STATUS page (the rotation moves on) into `frame`, not sealed; false when the
  // slot is not bound.
  bool next_status(const protocol::ResolvedRoles& roles, const StatusReport& report, protocol::Frame& frame) noexcept;
  // CALIB_PARAMS page `page` into `frame`, not sealed; false when the slot is not bound.
  static bool params(const protocol::ResolvedRoles& roles, int page, const ParamsReport& report,
                     protocol::Frame& frame) noexcept;
  // The page the CALIB_PARAMS rotation sends next (and moves on).
  int next_params_page() noexcept;

 private:
  std::size_t status_index_ = 0;  // into kStatusPageOrder
  int params_page_ = 0;
};

}  // namespace anglegw::gateway
