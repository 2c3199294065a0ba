#pragma once
// One sensor's pipeline, per received frame:
//   E2E check → decode by role → calibration for the current temperature → angle → plausibility
//   → online adaptation → multi-turn unwrap → zero offset → rate → flags → encode ANGLE_OUT
//   → counter and CRC.
// Plus CALIB_CMD handling (SET_ZERO, CLEAR_ZERO, RESET_ONLINE, SAVE → CALIB_ACK) and the cyclic
// frames (ANGLE_OUT in cyclic mode, GW_STATUS, CALIB_PARAMS), driven by on_tick().
//
// The pipeline knows no sockets, files or clocks: time is the frame's timestamp (whole
// microseconds, so live and replayed runs give the same payloads), output goes into an
// OutputBuffer, persistence is a PersistState the owner saves. No allocation per frame.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "anglegw/calib/apply.hpp"
#include "anglegw/calib/online.hpp"
#include "anglegw/calib/store.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/rate_estimator.hpp"
#include "anglegw/gateway/turn_tracker.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::gateway {

// Frames a pipeline produced for one input or tick; the owner sends or logs them in order.
struct OutputBuffer {
  static constexpr std::size_t kCapacity = 16;
  std::array<protocol::Frame, kCapacity> frames{};
  std::size_t count = 0;
  bool push(const protocol::Frame& frame) {
    if (count == kCapacity) return false;
    frames[count++] = frame;
    return true;
  }
  void clear() { count = 0; }
};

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
};
// BUS_STATE values (the transport's bus state, plus the interface being down).
enum class BusStateValue : std::uint8_t { kErrorActive = 0, kErrorWarning = 1, kErrorPassive = 2, kBusOff = 3, kInterfaceDown = 4 };

struct PipelineCounters {
  std::uint64_t received = 0;        // sensor frames received (all)
  std::uint64_t used = 0;            // sensor frames that produced a valid angle
  std::uint64_t sent = 0;            // ANGLE_OUT frames produced
  std::uint64_t dropped = 0;         // output frames the transport could not send (set by the owner)
  std::uint64_t signal_faults = 0;   // frames not used: radius, step, SENSOR_STATUS, missing signal
  std::uint64_t radius_faults = 0;
  std::uint64_t step_faults = 0;
  std::uint64_t status_faults = 0;   // SENSOR_STATUS not OK
  std::uint64_t stuck_faults = 0;    // x and y frozen (stuck ADC)
  std::uint64_t timeout_resyncs = 0; // counter resynchronised after an input timeout (in e2e.resync too)
  std::uint64_t input_timeouts = 0;  // input went stale (cyclic mode)
  std::uint64_t commands = 0;
  std::uint64_t commands_refused = 0;
  std::uint64_t online_updates = 0;
  std::uint64_t saturated = 0;       // ANGLE beyond its signal's range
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
  std::uint64_t urgent_generation = 0;  // last change that must be saved at once (turn, zero, command)
};

class SensorPipeline {
 public:
  // `roles` must outlive the pipeline. `stored`: the sensor's calibration store content (EOL sets,
  // online state, zero, turn state), or nullopt when there is none yet.
  [[nodiscard]] static Result<SensorPipeline, Error> create(const config::SensorConfig& config,
                                                                  const protocol::ResolvedRoles& roles,
                                                                  const std::optional<calib::SensorCalibration>& stored);

  // Whether the frame is this sensor's input (SENSOR_RAW or CALIB_CMD).
  [[nodiscard]] bool accepts(const protocol::Frame& frame) const noexcept;
  // Processes one input frame at its timestamp; appends the resulting frames to `out`.
  void on_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept;
  // Emits the cyclic frames due at `now_ns` (GW_STATUS, CALIB_PARAMS, ANGLE_OUT in cyclic mode).
  void on_tick(std::int64_t now_ns, OutputBuffer& out) noexcept;
  // The earliest time on_tick() has something to do; INT64_MAX when nothing is cyclic.
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept;

  // The owner reports transport state for GW_STATUS.
  void set_bus_state(BusStateValue state) noexcept { bus_state_ = state; }
  void add_dropped(std::uint64_t frames) noexcept { counters_.dropped += frames; }

  // A snapshot: the E2E counts come from the checkers, so the frame path copies none of them.
  [[nodiscard]] PipelineCounters counters() const noexcept;
  [[nodiscard]] const PersistState& persist_state() const noexcept { return persist_; }
  // The store content for a save (EOL sets from start-up plus the current state).
  [[nodiscard]] calib::SensorCalibration calibration_for_store() const;
  // SAVE command: the owner performs the save and reports the result through this callback.
  using SaveFunction = bool (*)(void* context, const SensorPipeline& pipeline);
  void set_save_function(SaveFunction function, void* context) noexcept {
    save_function_ = function;
    save_context_ = context;
  }

  // Carries the runtime state (turn, zero, online estimate, E2E counters, rate, flags) of a
  // previous pipeline over, for a SIGHUP reload that must not disturb the outputs.
  void adopt_runtime_state(const SensorPipeline& previous) noexcept;

  [[nodiscard]] int sensor_number() const noexcept { return config_.number; }
  [[nodiscard]] bool calibrated() const noexcept;
  [[nodiscard]] CalibSource calib_source() const noexcept;
  [[nodiscard]] double last_angle_deg() const noexcept { return last_angle_deg_; }
  [[nodiscard]] double last_rate_deg_s() const noexcept { return last_rate_deg_s_; }
  [[nodiscard]] bool turn_unknown() const noexcept { return tracker_.turn_unknown(); }
  [[nodiscard]] double temperature_c() const noexcept { return temperature_c_; }
  [[nodiscard]] double online_quality() const noexcept { return online_quality_; }
  // The input cycle as measured over the last second of frames (the configured one before that).
  [[nodiscard]] double input_period_ms() const noexcept { return static_cast<double>(input_period_ns_) * 1e-6; }
  [[nodiscard]] const config::SensorConfig& config() const noexcept { return config_; }

 private:
  SensorPipeline(const config::SensorConfig& config, const protocol::ResolvedRoles& roles);

  struct Sample {  // one decoded sensor frame that passed the signal checks
    double x = 0.0, y = 0.0;
    calib::AngleSample angle{};
    bool gap_beyond_half_turn = false;  // since the last valid frame: too long to unwrap across
  };
  void process_sensor_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept;
  // Signal checks (roles present, stuck, SENSOR_STATUS, radius, angle step): false, with the
  // reason counted, when the frame must not be used.
  bool check_sample(std::span<const std::uint8_t> payload, std::int64_t now_ns, Sample& sample) noexcept;
  // Online adaptation, turn, rate and the published angle from a checked sample.
  void use_sample(const Sample& sample, std::int64_t now_ns) noexcept;
  void process_command_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept;
  CommandResult execute(Command command, std::int64_t now_ns) noexcept;
  bool ensure_corrector(double x, double y) noexcept;
  void online_add(double x, double y, double temperature_c) noexcept;
  void emit_angle(std::int64_t now_ns, OutputBuffer& out) noexcept;
  void emit_status_page(std::int64_t now_ns, OutputBuffer& out) noexcept;
  void emit_params_page(std::int64_t now_ns, int page, OutputBuffer& out) noexcept;
  void mark_persist(bool urgent) noexcept;
  void advance_sender_clock(const protocol::E2eResult& e2e, std::int64_t now_ns) noexcept;
  [[nodiscard]] bool stale(std::int64_t now_ns) const noexcept;
  // SENSOR_RAW's E2E counts, resynchronisations after an input timeout included.
  [[nodiscard]] protocol::E2eCounters input_e2e_counters() const noexcept;
  [[nodiscard]] std::int64_t input_timeout_ns() const noexcept;
  [[nodiscard]] std::int64_t counter_gap_limit_ns() const noexcept;

  config::SensorConfig config_;
  const protocol::ResolvedRoles* roles_;
  const protocol::BoundMessage* input_ = nullptr;
  const protocol::BoundMessage* command_ = nullptr;

  // Calibration
  calib::SensorCalibration stored_;  // EOL records etc. from start-up (for saves)
  bool has_eol_ = false;
  std::optional<calib::Corrector> corrector_;
  std::optional<calib::RlsConicEstimator> rls_;
  std::optional<calib::MinMaxEstimator> minmax_;
  double online_quality_ = 0.0;
  bool params_changed_ = false;

  // E2E
  protocol::E2eChecker input_checker_;
  protocol::E2eChecker command_checker_;
  protocol::InputErrorHold input_error_;
  std::array<protocol::E2eSealer, protocol::kMessageSlotCount> sealers_{};

  // Angle state
  TurnTracker tracker_;
  // ANGLE_RATE and SET_ZERO's guard: the slope of the single-turn angle unwrapped frame to frame
  // (the published multi-turn angle moves with it; it also runs while the turn is unknown).
  RateEstimator shaft_rate_;
  double shaft_unwrapped_deg_ = 0.0;
  bool shaft_tracked_ = false;  // a valid frame since start or since the last long gap
  // The reset policy re-based the turn: the next ANGLE_OUT carries TURN_UNKNOWN = 1 (and
  // ANGLE_VALID = 0) once, so receivers see the reset.
  bool turn_reset_unpublished_ = false;
  // emit_angle()'s frame when the output buffer is full: built and counted, not sent. A member, not
  // a local, so the frame path does not zero 88 bytes per call for it.
  protocol::Frame unsent_angle_frame_{};
  double zero_offset_deg_ = 0.0;
  bool have_valid_ = false;          // a valid angle was published since start
  bool last_sample_valid_ = false;   // the newest sensor frame was valid
  std::int64_t last_valid_ns_ = 0;
  double last_single_deg_ = 0.0;     // calibrated single-turn angle of the last valid frame
  double last_angle_deg_ = 0.0;      // published ANGLE of the last valid frame
  double last_rate_deg_s_ = 0.0;
  double temperature_c_ = 25.0;
  bool signal_fault_ = false;        // of the newest frame
  bool angle_saturated_ = false;
  bool was_stale_ = false;
  double last_persisted_angle_deg_ = 0.0;
  // Sender clock: the sensor's cycle × frames elapsed by its E2E counter. Rate and plausibility use
  // it, not kernel receive times, which USB adapters and loaded hosts deliver in bunches.
  std::int64_t sender_time_ns_ = 0;
  std::int64_t last_valid_sender_ns_ = 0;
  std::int64_t last_accepted_rx_ns_ = -1;
  std::int64_t input_period_ns_ = 1'000'000;  // configured / DBC cycle, then measured
  std::int64_t period_anchor_ns_ = 0;
  std::int64_t period_anchor_frames_ = 0;
  bool period_measured_ = false;
  std::int64_t startup_interval_ns_ = 0;  // longest interval before the cycle is measured
  double last_x_ = 0.0, last_y_ = 0.0;  // raw inputs of the previous frame (stuck detection)
  int unchanged_frames_ = 0;

  // Cyclic scheduling (ns); 0 period = not cyclic
  std::int64_t angle_period_ns_ = 0;
  std::int64_t status_period_ns_ = 0;
  std::int64_t params_period_ns_ = 0;
  std::int64_t configured_period_ns_ = 1'000'000;
  std::int64_t next_angle_ns_ = 0;
  std::int64_t next_status_ns_ = 0;
  std::int64_t next_params_ns_ = 0;
  std::int64_t start_ns_ = -1;       // time of the first frame or tick
  int status_page_ = 0;
  int params_page_ = 0;

  BusStateValue bus_state_ = BusStateValue::kErrorActive;
  PipelineCounters counters_;  // e2e and command_e2e unused: counters() takes them from the checkers
  PersistState persist_;
  SaveFunction save_function_ = nullptr;
  void* save_context_ = nullptr;
};

}  // namespace anglegw::gateway
