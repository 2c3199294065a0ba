#pragma once
// The values a SensorPipeline and its units share: the DBC's enumerations (CALIB_SOURCE, COMMAND,
// RESULT, BUS_STATE), the counters behind --stats and GW_STATUS, and what the owner persists.

#include <array>
#include <cstdint>

#include "anglegw/calib/online.hpp"
#include "anglegw/protocol/e2e.hpp"

namespace anglegw::gateway {

// GW_STATUS pages in the order they go out (dbc/anglegw.dbc's STATUS_PAGE values).
inline constexpr std::array<int, 8> kStatusPageOrder = {0, 1, 2, 3, 4, 5, 6, 7};
inline constexpr int kParamsPages = 7;  // CALIB_PARAMS pages

// Values of the DBC's CALIB_SOURCE, COMMAND and RESULT tables (dbc/anglegw.dbc).
enum class CalibSource : std::uint8_t { kNone = 0, kEol = 1, kEolOnline = 2, kOnline = 3 };
enum class Command : std::uint8_t { kNop = 0, kSetZero = 1, kClearZero = 2, kResetOnline = 3, kSave = 4 };
enum class CommandResult : std::uint8_t {
  kDone = 0,
  kRefusedDisabled = 1,
  kRefusedRateTooHigh = 2,
  kRefusedNoValidAngle = 3,
  kRefusedUnknownCommand = 4,
  kRefusedNoEolSet = 5,
  kFailedStore = 6,
  kRefusedBusy = 7,
  kRefusedE2e = 8,
  kRefusedAuth = 9,   // MAC wrong, or the freshness not above the last accepted (a replay)
  kRefusedNoKey = 10, // no [gateway] command_key_file: no state-changing command is accepted
};
// BUS_STATE values (the transport's bus state, plus the interface being down).
enum class BusStateValue : std::uint8_t { kErrorActive = 0, kErrorWarning = 1, kErrorPassive = 2, kBusOff = 3, kInterfaceDown = 4 };

struct PipelineCounters {
  std::uint64_t received = 0;        // sensor frames received (all)
  std::uint64_t used = 0;            // sensor frames that produced a valid angle
  std::uint64_t sent = 0;            // ANGLE_OUT frames produced
  std::uint64_t dropped = 0;         // output frames built but not sent: no room, or the transport refused
  std::uint64_t signal_faults = 0;   // frames not used: radius, step, SENSOR_STATUS, rails, missing signal
  std::uint64_t radius_faults = 0;
  std::uint64_t step_faults = 0;
  std::uint64_t status_faults = 0;   // SENSOR_STATUS not OK
  std::uint64_t stuck_faults = 0;    // x and y frozen (stuck ADC)
  std::uint64_t input_saturated = 0; // x or y at an ADC rail (clipped; GW_STATUS page 7 SATURATED)
  std::uint64_t timeout_resyncs = 0; // counter resynchronised after an input timeout (in e2e.resync too)
  std::uint64_t input_timeouts = 0;  // input went stale (cyclic mode)
  std::uint64_t commands = 0;
  std::uint64_t commands_refused = 0;
  std::uint64_t commands_refused_auth = 0;  // REFUSED_AUTH (wrong MAC, replayed or stale freshness)
  std::uint64_t acks_suppressed = 0;        // REFUSED_AUTH/REFUSED_E2E answers left out (rate limit)
  std::uint64_t online_updates = 0;
  std::uint64_t saturated = 0;       // ANGLE or ANGLE_RATE beyond its signal's range
  // ANGLE_OUT frames not sent: the output message has no validity signal and the angle was not
  // valid (or not representable): a missing frame, never a wrong one (GW_STATUS page 7 WITHHELD)
  std::uint64_t withheld = 0;
  std::uint64_t store_writes = 0;    // of this sensor's store, set by the owner (GW_STATUS page 6)
  std::uint64_t store_failures = 0;
  protocol::E2eCounters e2e{};       // of SENSOR_RAW: rejected by reason, lost, resync
  protocol::E2eCounters command_e2e{};
};

// What the owner persists (to the calibration store) when `generation` changed.
struct PersistState {
  std::uint64_t generation = 0;  // bumped on every change worth saving
  std::int64_t turn_count = 0;
  double angle_deg = 0.0;        // multi-turn angle before the zero offset
  double zero_offset_deg = 0.0;
  calib::OnlineState online{};
  std::uint64_t urgent_generation = 0;  // last change to save at once, within the budget (commands)
};

}  // namespace anglegw::gateway
