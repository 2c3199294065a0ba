#pragma once
// One sensor's pipeline, per received frame:
//   E2E check → decode by role → calibration for the current temperature → angle → plausibility
//   → online adaptation → multi-turn unwrap → zero offset → rate → flags → encode ANGLE_OUT
//   → counter and CRC.
// Plus CALIB_CMD handling (SET_ZERO, CLEAR_ZERO, RESET_ONLINE, SAVE → CALIB_ACK) and the cyclic
// frames (ANGLE_OUT in cyclic mode, GW_STATUS, CALIB_PARAMS), driven by on_tick().
//
// The pipeline knows no sockets, files or clocks. Each input frame comes with two times: its own
// timestamp (the kernel's receive time live, the log's time in a replay: the sender clock's
// measure and the time of the frames it causes) and `now_ns`, the loop's clock (CLOCK_MONOTONIC
// live, the same log time in a replay: gaps, timeouts, schedules), so a step of the wall clock
// neither stops cyclic frames nor fakes a silence. Both are taken in whole microseconds, so live
// and replayed runs give the same payloads. Output goes into an OutputBuffer, persistence is a
// PersistState the owner saves. No allocation per frame.
//
// Its parts, each with one job: SenderClock (measured cycle, gaps), Plausibility (stuck, status,
// step), CalibrationState (corrector, online estimator), CommandHandler (CALIB_CMD checks and
// CALIB_ACK), CyclicSchedule (when), StatusPages (GW_STATUS and CALIB_PARAMS contents); their
// state and the angle's form one RuntimeState, which a reload carries (runtime_state.hpp).

#include <cstdint>
#include <optional>
#include <span>

#include "anglegw/calib/store.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/output_buffer.hpp"
#include "anglegw/gateway/pipeline_values.hpp"
#include "anglegw/gateway/runtime_state.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::gateway {

class SensorPipeline {
 public:
  // `roles` must outlive the pipeline. `stored`: the sensor's calibration store content (EOL sets,
  // online state, zero, turn state), or nullopt when there is none yet. Fails, naming the key, for
  // a configuration value out of its range (config::validate) or a binding without the messages
  // and roles the pipeline needs.
  [[nodiscard]] static Result<SensorPipeline, Error> create(const config::SensorConfig& config,
                                                            const protocol::ResolvedRoles& roles,
                                                            const std::optional<calib::SensorCalibration>& stored);

  // Whether the frame is this sensor's input (SENSOR_RAW or CALIB_CMD).
  [[nodiscard]] bool accepts(const protocol::Frame& frame) const noexcept;
  // Processes one input frame; appends the resulting frames to `out`.
  void on_frame(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept;
  // A replay's frame: the loop's time is the frame's.
  void on_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept { on_frame(frame, frame.timestamp_ns, out); }
  // Emits the cyclic frames due at `now_ns` (GW_STATUS, CALIB_PARAMS, ANGLE_OUT in cyclic mode).
  void on_tick(std::int64_t now_ns, OutputBuffer& out) noexcept;
  // The earliest time on_tick() has something to do; INT64_MAX when nothing is cyclic.
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept { return state_.schedule.next_deadline_ns(); }

  // The owner reports transport state for GW_STATUS, and the output frames it could not send.
  void set_bus_state(BusStateValue state) noexcept { state_.bus_state = state; }
  void add_dropped(std::uint64_t frames) noexcept { state_.counters.dropped += frames; }
  // The store writer's counts of this sensor's store, for GW_STATUS page 6 and --stats.
  void set_store_counts(std::uint64_t writes, std::uint64_t failures) noexcept {
    state_.counters.store_writes = writes;
    state_.counters.store_failures = failures;
  }

  // A snapshot: the E2E counts come from the checkers, so the frame path copies none of them.
  [[nodiscard]] PipelineCounters counters() const noexcept;
  [[nodiscard]] const PersistState& persist_state() const noexcept { return state_.persist; }
  // The store content for a save (EOL sets from start-up plus the current state). `clean_stop`:
  // the gateway's last write before a clean stop, which marks a known turn restorable.
  [[nodiscard]] calib::SensorCalibration calibration_for_store(bool clean_stop = false) const;
  // The store could not record that a gateway holds it: a turn restored from it is not trusted.
  void distrust_turn() noexcept {
    if (state_.angle.tracker.has_angle()) state_.angle.tracker.mark_unknown();
  }
  // An authenticated state-changing command that passed its checks takes effect only once its
  // new freshness is durable. The owner's function posts that write (SAVE: and the store's) to
  // its writer thread, within the write budget, and says what it did; complete_command() then
  // runs it. kNoStore: nothing is persisted (a replay without store): the command runs at once,
  // except SAVE (FAILED_STORE).
  enum class CommandWrite : std::uint8_t { kPosted, kNoStore, kBusy };
  using CommandWriteFunction = CommandWrite (*)(void* context, const SensorPipeline& pipeline, std::uint32_t freshness,
                                                bool save);
  void set_command_writer(CommandWriteFunction function, void* context) noexcept {
    command_writer_ = function;
    command_writer_context_ = context;
  }
  // The owner's writer finished the in-flight command's write (`durable`: it is on disk): the
  // command runs (its guards checked again) or fails with FAILED_STORE; its CALIB_ACK into `out`.
  void complete_command(bool durable, std::int64_t now_ns, OutputBuffer& out) noexcept;
  [[nodiscard]] bool command_in_flight() const noexcept { return state_.command_in_flight.has_value(); }
  // The key's authenticator (owned by the gateway; nullptr: no key) and the freshness on disk.
  void set_authenticator(const protocol::CommandAuthenticator* authenticator) noexcept {
    authenticator_ = authenticator;
    state_.commands.set_authenticator(authenticator);
  }
  void set_command_freshness(std::uint32_t value) noexcept { state_.commands.set_freshness(value); }
  [[nodiscard]] std::uint32_t command_freshness() const noexcept { return state_.commands.freshness(); }

  // SIGHUP: takes the runtime state of `previous` (the same sensor before the reload) and applies
  // this pipeline's configuration and binding to it; see runtime_state.hpp for what is not carried.
  void adopt(const SensorPipeline& previous);

  [[nodiscard]] int sensor_number() const noexcept { return config_.number; }
  [[nodiscard]] bool calibrated() const noexcept { return state_.calibration.calibrated(); }
  [[nodiscard]] CalibSource calib_source() const noexcept { return state_.calibration.source(); }
  [[nodiscard]] double last_angle_deg() const noexcept { return state_.angle.last_angle_deg; }
  [[nodiscard]] double last_rate_deg_s() const noexcept { return state_.angle.last_rate_deg_s; }
  [[nodiscard]] bool turn_unknown() const noexcept { return state_.angle.tracker.turn_unknown(); }
  [[nodiscard]] double temperature_c() const noexcept { return state_.temperature_c; }
  [[nodiscard]] double online_quality() const noexcept { return state_.calibration.quality(); }
  // The input cycle as measured over the last second of frames (the configured one before that).
  [[nodiscard]] double input_period_ms() const noexcept {
    return static_cast<double>(state_.sender_clock.period_ns()) * 1e-6;
  }
  [[nodiscard]] const config::SensorConfig& config() const noexcept { return config_; }

 private:
  SensorPipeline(const config::SensorConfig& config, const protocol::ResolvedRoles& roles);

  struct Sample {  // one decoded sensor frame that passed the signal checks
    double x = 0.0, y = 0.0;
    calib::AngleSample angle{};
    bool gap_beyond_half_turn = false;  // since the last valid frame: too long to unwrap across
    bool estimator_fed = false;         // uncalibrated: the estimator already has it (check_sample)
  };
  // Applies config_ and roles_ to state_ (create and adopt): every configuration value in one place.
  void apply_configuration();
  void process_sensor_frame(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept;
  // Signal checks (roles present, stuck, SENSOR_STATUS, radius, angle step): false, with the
  // reason counted, when the frame must not be used.
  bool check_sample(std::span<const std::uint8_t> payload, std::int64_t now_ns, Sample& sample) noexcept;
  void count_fault(SampleFault fault) noexcept;
  // Feeds the online estimator (counted, persisted and reported when it updates).
  void adapt(const Sample& sample) noexcept;
  // Online adaptation, turn, rate and the published angle from a checked sample.
  void use_sample(const Sample& sample, std::int64_t now_ns) noexcept;
  void process_command_frame(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept;
  // The guards of a state-changing command (valid angle, shaft rate, EOL set): kDone when it may run.
  [[nodiscard]] CommandResult check_command(Command command, std::int64_t now_ns) const noexcept;
  // Checks and runs a command now (its freshness is durable, or nothing is persisted).
  CommandResult execute(Command command, std::int64_t now_ns) noexcept;
  void set_zero() noexcept;
  void send_ack(const CommandRequest& request, CommandResult result, std::int64_t time_ns, OutputBuffer& out) noexcept;
  void emit_angle(std::int64_t time_ns, std::int64_t now_ns, OutputBuffer& out) noexcept;
  [[gnu::cold]] void emit_angle_without_room(std::int64_t time_ns, std::int64_t now_ns) noexcept;
  enum class AngleFrame : std::uint8_t { kUnbound, kBuilt, kWithheld };
  AngleFrame build_angle(std::int64_t time_ns, std::int64_t now_ns, protocol::Frame& frame) noexcept;
  void emit_status_page(std::int64_t now_ns, OutputBuffer& out) noexcept;
  void emit_params_page(std::int64_t now_ns, int page, OutputBuffer& out) noexcept;
  void emit_all_params_pages(std::int64_t now_ns, OutputBuffer& out) noexcept;
  // Seals `frame` for its slot and appends it; a frame that finds no room is counted dropped.
  void seal_and_push(protocol::MessageSlot slot, protocol::Frame& frame, OutputBuffer& out) noexcept;
  void mark_persist(bool urgent) noexcept;
  [[nodiscard]] bool stale(std::int64_t now_ns) const noexcept;
  // SENSOR_RAW's E2E counts, resynchronisations after an input timeout included.
  [[nodiscard]] protocol::E2eCounters input_e2e_counters() const noexcept;

  config::SensorConfig config_;
  const protocol::ResolvedRoles* roles_;
  const protocol::BoundMessage* input_ = nullptr;
  const protocol::BoundMessage* command_ = nullptr;
  bool has_validity_signal_ = true;  // ANGLE_OUT has a validity role: else an invalid angle is withheld
  RuntimeState state_;
  CommandWriteFunction command_writer_ = nullptr;
  void* command_writer_context_ = nullptr;
  const protocol::CommandAuthenticator* authenticator_ = nullptr;
};

}  // namespace anglegw::gateway
