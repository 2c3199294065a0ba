#pragma once
// Everything a SensorPipeline learns while it runs, as one value. A SIGHUP reload carries it whole
// into the pipeline built from the new configuration (SensorPipeline::adopt), which then applies
// every configuration value to it again: no configuration value lives in here unsettable.
//
// Not carried, and why:
//   - the configuration and the binding themselves: every key of the new configuration applies
//     (periods, limits, windows, the turn policy, the INPUT_ERROR hold, E2E algorithms and ids);
//   - the E2E counter history of a message whose counter field moved: the old values mean nothing
//     in the new field, so its next frame starts the history again (kInitial); counts carry on;
//   - the calibration (corrector, online estimator, ONLINE_QUALITY) when the store's EOL sets
//     changed on disk: the new sets apply, with the store's online state, as on a start;
//   - the temperature when the input has no temperature signal: the new default_temperature_c;
//   - the store paths and the SAVE callback: the Gateway sets them for the new pipelines.

#include <array>
#include <optional>
#include <cstdint>

#include "anglegw/gateway/calibration_state.hpp"
#include "anglegw/gateway/command_handler.hpp"
#include "anglegw/gateway/cyclic_schedule.hpp"
#include "anglegw/gateway/pipeline_values.hpp"
#include "anglegw/gateway/plausibility.hpp"
#include "anglegw/gateway/rate_estimator.hpp"
#include "anglegw/gateway/sender_clock.hpp"
#include "anglegw/gateway/status_pages.hpp"
#include "anglegw/gateway/turn_tracker.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::gateway {

// The published angle and what it is built from.
struct AngleState {
  TurnTracker tracker;
  double shaft_unwrapped_deg = 0.0;
  bool shaft_tracked = false;  // a valid frame since start or since the last long gap
  // The reset policy re-based the turn: the next ANGLE_OUT carries TURN_UNKNOWN = 1 (and
  // ANGLE_VALID = 0) once, so receivers see the reset.
  bool turn_reset_unpublished = false;
  bool have_valid = false;         // a valid angle was published since start
  bool last_sample_valid = false;  // the newest sensor frame was valid
  bool signal_fault = false;       // of the newest frame
  bool angle_saturated = false;
  bool was_stale = false;          // the last cyclic ANGLE_OUT was INPUT_STALE (counted once)
  bool calibration_engaged = false;  // the first online estimate of an uncalibrated sensor, this frame
  double zero_offset_deg = 0.0;
  std::int64_t last_valid_ns = 0;  // loop time of the last valid frame
  std::int64_t last_valid_sender_ns = 0;
  double last_single_deg = 0.0;    // calibrated single-turn angle of the last valid frame
  double last_angle_deg = 0.0;     // published ANGLE of the last valid frame
  double last_rate_deg_s = 0.0;
  // ANGLE_RATE and SET_ZERO's guard: the slope of the single-turn angle unwrapped frame to frame
  // (the published multi-turn angle moves with it; it also runs while the turn is unknown). Last:
  // its 4 KB ring would part the small fields above from each other.
  RateEstimator shaft_rate;
};

// The small state every frame touches first, then the large parts (rate ring, corrector tables).
struct RuntimeState {
  double temperature_c = 25.0;
  bool temperature_from_input = false;  // read from a frame (else the configured default)
  bool params_changed = false;          // send every CALIB_PARAMS page at the next chance
  BusStateValue bus_state = BusStateValue::kErrorActive;
  SenderClock sender_clock;
  Plausibility plausibility;
  protocol::E2eChecker input_checker;
  protocol::InputErrorHold input_error;
  std::array<protocol::E2eSealer, protocol::kMessageSlotCount> sealers{};
  CyclicSchedule schedule;
  StatusPages pages;
  PipelineCounters counters;  // e2e and command_e2e unused: counters() takes them from the checkers
  PersistState persist;
  CommandHandler commands;
  // The authenticated command waiting for its freshness to be durable (one at a time).
  std::optional<CommandRequest> command_in_flight;
  CalibrationState calibration;
  AngleState angle;
};

}  // namespace anglegw::gateway
