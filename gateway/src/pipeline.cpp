#include "anglegw/gateway/pipeline.hpp"

#include <algorithm>
#include <cmath>

#include "anglegw/protocol/signal_range.hpp"

namespace anglegw::gateway {

using protocol::MessageSlot;
using protocol::Role;

namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::int64_t kDefaultCyclicAngleNs = 10 * kNsPerMs;  // cyclic ANGLE_OUT without a period
constexpr std::int64_t kDefaultInputCycleNs = kNsPerMs;         // SENSOR_RAW without a period

// Both modes work in whole microseconds (candump resolution): live and replay agree.
std::int64_t to_microsecond_grid(std::int64_t timestamp_ns) { return timestamp_ns / 1000 * 1000; }

// Periods and durations come from a validated configuration (config::validate: finite, within
// their ranges), so these casts are defined; whole microseconds (see docs/configuration.md).
std::int64_t period_ns(double configured_ms, const protocol::BoundMessage* message) {
  if (configured_ms > 0) return static_cast<std::int64_t>(configured_ms * 1e6);
  if (message && message->message && message->message->cycle_time_ms && *message->message->cycle_time_ms > 0) {
    return static_cast<std::int64_t>(*message->message->cycle_time_ms) * kNsPerMs;
  }
  return 0;
}

std::int64_t ms_to_ns(double ms) { return static_cast<std::int64_t>(ms * 1e6); }

// The rails: the configured ADC range, else each raw signal's DBC range (int16 when unknown).
calib::RailDetector rails_of(const config::SensorConfig& config, const protocol::ResolvedRoles& roles) {
  if (config.adc_min && config.adc_max) return calib::RailDetector(calib::AdcRange{*config.adc_min, *config.adc_max});
  const auto range = [&](Role role) {
    const auto r = protocol::readable_range(roles, role);
    return r ? calib::AdcRange{r->min, r->max} : calib::AdcRange{};
  };
  return calib::RailDetector(range(Role::kRawX), range(Role::kRawY));
}

}  // namespace

SensorPipeline::SensorPipeline(const config::SensorConfig& config, const protocol::ResolvedRoles& roles)
    : config_(config), roles_(&roles) {}

Result<SensorPipeline, Error> SensorPipeline::create(const config::SensorConfig& config,
                                                     const protocol::ResolvedRoles& roles,
                                                     const std::optional<calib::SensorCalibration>& stored) {
  if (auto valid = config::validate(config); !valid) return unexpected(valid.error());
  SensorPipeline pipeline(config, roles);
  pipeline.input_ = roles.message(MessageSlot::kSensorRaw);
  if (!pipeline.input_) return unexpected(Error::bad_data("sensor input message (sensor_raw) is not bound"));
  if (!roles.bound(Role::kRawX) || !roles.bound(Role::kRawY)) {
    return unexpected(Error::bad_data("roles raw_x and raw_y must be bound"));
  }
  if (!roles.message(MessageSlot::kAngleOut) || !roles.bound(Role::kAngle)) {
    return unexpected(Error::bad_data("output message (angle_out) and role angle must be bound"));
  }
  // With commands disabled, CALIB_CMD is still acknowledged (refused) so a tester knows why.
  pipeline.command_ = roles.message(MessageSlot::kCalibCmd);
  pipeline.has_validity_signal_ = roles.bound(Role::kAngleValid);

  RuntimeState& state = pipeline.state_;
  auto calibration = CalibrationState::create(stored, config);
  if (!calibration) return unexpected(calibration.error());
  state.calibration = std::move(calibration.value());
  if (stored) {
    state.angle.zero_offset_deg = stored->zero_offset_deg;
    // A gateway held this store before: its turn is trusted only after a clean stop, and only
    // when the configuration opts in (one sensor cannot see whole turns made while it was off).
    if (stored->has_turn_state) {
      if (config.restore_turn_after_clean_stop && stored->clean_stop) {
        state.angle.tracker.restore({stored->turn_count, stored->angle_deg});
      } else {
        state.angle.tracker.mark_unknown();
      }
    }
  }
  pipeline.apply_configuration();
  state.persist.turn_count = state.angle.tracker.state().turn_count;
  state.persist.angle_deg = state.angle.tracker.state().angle_deg;
  state.persist.zero_offset_deg = state.angle.zero_offset_deg;
  state.persist.online = state.calibration.online();
  return pipeline;
}

void SensorPipeline::apply_configuration() {
  RuntimeState& state = state_;
  state.angle.tracker.set_policy(config_.turn_unknown_policy);
  state.plausibility.set_rails(rails_of(config_, *roles_));
  state.angle.shaft_rate.set_window_ns(ms_to_ns(config_.rate_window_ms));
  state.input_error.set_hold_ns(ms_to_ns(config_.input_error_hold_ms));
  if (!state.temperature_from_input) state.temperature_c = config_.default_temperature_c;
  const std::int64_t input_cycle_ns = period_ns(config_.input_cycle_ms, input_);
  state.sender_clock.set_configured_period_ns(input_cycle_ns > 0 ? input_cycle_ns : kDefaultInputCycleNs);

  // E2E: the binding's protection, the counter jumps the configuration accepts. The input timeout
  // follows the measured cycle (stale()), so the checker's own fixed timeout is off: the pipeline
  // resynchronises it after a silence.
  protocol::E2eConfig input_e2e = input_->e2e;
  input_e2e.max_delta = static_cast<std::uint8_t>(config_.counter_max_delta);
  input_e2e.timeout_ns = 0;
  protocol::E2eChecker input_checker(input_e2e);
  input_checker.adopt_history(state.input_checker);
  state.input_checker = input_checker;
  state.commands.set_e2e(command_ ? command_->e2e : protocol::E2eConfig{});
  state.commands.set_authenticator(authenticator_);
  for (std::size_t slot = 0; slot < protocol::kMessageSlotCount; ++slot) {
    const auto* bound = roles_->message(static_cast<MessageSlot>(slot));
    state.sealers[slot] = protocol::E2eSealer(bound ? bound->e2e : protocol::E2eConfig{},
                                              state.sealers[slot].next_counter());
  }

  CyclicPeriods periods{};
  if (config_.mode == config::OutputMode::kCyclic) {
    periods[0] = period_ns(config_.cycle_ms, roles_->message(MessageSlot::kAngleOut));
    if (periods[0] <= 0) periods[0] = kDefaultCyclicAngleNs;
  }
  periods[1] = period_ns(config_.status_cycle_ms, roles_->message(MessageSlot::kGwStatus));
  periods[2] = period_ns(config_.params_cycle_ms, roles_->message(MessageSlot::kCalibParams));
  state.schedule.set_periods(periods);
}

void SensorPipeline::adopt(const SensorPipeline& previous) {
  CalibrationState from_store = std::move(state_.calibration);
  state_ = previous.state_;
  if (!state_.calibration.same_eol_as(from_store)) {
    state_.calibration = std::move(from_store);  // new EOL sets on disk: as on a start
  } else {
    state_.calibration.reconfigure(config_);
  }
  state_.params_changed = true;  // receivers see the parameters in force at once
  apply_configuration();
}

bool SensorPipeline::accepts(const protocol::Frame& frame) const noexcept {
  const protocol::FrameKey key{frame.id, frame.extended};
  return key == input_->key() || (command_ && key == command_->key());
}

void SensorPipeline::on_frame(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept {
  if (frame.is_error() || frame.is_rtr()) return;
  now_ns = to_microsecond_grid(now_ns);
  if (!state_.schedule.started()) state_.schedule.start(now_ns);
  const protocol::FrameKey key{frame.id, frame.extended};
  if (key == input_->key()) {
    process_sensor_frame(frame, now_ns, out);
  } else if (command_ && key == command_->key()) {
    process_command_frame(frame, now_ns, out);
  }
}

protocol::E2eCounters SensorPipeline::input_e2e_counters() const noexcept {
  protocol::E2eCounters e2e = state_.input_checker.counters();
  e2e.resync += state_.counters.timeout_resyncs;
  return e2e;
}

PipelineCounters SensorPipeline::counters() const noexcept {
  PipelineCounters c = state_.counters;
  c.e2e = input_e2e_counters();
  c.command_e2e = state_.commands.checker().counters();
  return c;
}

void SensorPipeline::process_sensor_frame(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept {
  RuntimeState& s = state_;
  const std::int64_t rx_ns = to_microsecond_grid(frame.timestamp_ns);
  ++s.counters.received;
  // The first frame after a silence the counter cannot explain resynchronises it: accepted,
  // counted and flagged.
  // A frame whose FD flag or length is not SENSOR_RAW's is a length reject before anything reads it.
  const bool fits = input_->fits(frame);
  const bool timed_out = fits && s.sender_clock.silence_beyond_counter(now_ns, s.input_checker.config().max_delta);
  if (timed_out) s.input_checker.reset();
  const protocol::E2eResult e2e = fits ? s.input_checker.check(frame.payload(), now_ns) : s.input_checker.reject_length();
  if (timed_out && e2e.accepted()) {
    ++s.counters.timeout_resyncs;
    s.input_error.trigger(now_ns);
  }
  s.input_error.update(e2e.status, now_ns);
  s.angle.signal_fault = false;
  s.angle.last_sample_valid = false;

  if (e2e.accepted()) {
    s.sender_clock.advance(e2e, s.input_checker.config().counter.present(), rx_ns, now_ns);
    Sample sample;
    if (check_sample(frame.payload(), now_ns, sample)) {
      use_sample(sample, now_ns);
    } else {
      s.angle.signal_fault = true;
      ++s.counters.signal_faults;
    }
  }
  s.angle.was_stale = false;
  if (s.schedule.period_ns(CyclicStream::kAngle) == 0) emit_angle(rx_ns, now_ns, out);
}

void SensorPipeline::count_fault(SampleFault fault) noexcept {
  PipelineCounters& c = state_.counters;
  switch (fault) {
    case SampleFault::kStuck: ++c.stuck_faults; break;
    case SampleFault::kStatus: ++c.status_faults; break;
    case SampleFault::kSaturated: ++c.input_saturated; break;
    case SampleFault::kRadius: ++c.radius_faults; break;
    case SampleFault::kStep: ++c.step_faults; break;
    case SampleFault::kMissing:
    case SampleFault::kNone: break;
  }
}

inline bool SensorPipeline::check_sample(std::span<const std::uint8_t> payload, std::int64_t now_ns,
                                         Sample& sample) noexcept {
  RuntimeState& s = state_;
  // The bool form of read(): no std::optional on the frame path (see roles.hpp).
  double status = 0.0;
  const bool has_x = roles_->read(Role::kRawX, payload, sample.x);
  const bool has_y = roles_->read(Role::kRawY, payload, sample.y);
  if (roles_->read(Role::kTemperature, payload, s.temperature_c)) s.temperature_from_input = true;
  const bool has_status = roles_->read(Role::kSensorStatus, payload, status);
  SampleFault fault =
      s.plausibility.check_inputs(has_x, has_y, sample.x, sample.y, has_status, status, config_.stuck_frames);
  if (fault == SampleFault::kNone) {
    if (s.calibration.ensure(sample.x, sample.y, s.temperature_c)) {
      // Uncalibrated, the radius band judges against a guess: the estimator needs every live sample
      // off the rails to cover the turn (those outside the band are not published all the same).
      if (!s.calibration.calibrated()) {
        sample.estimator_fed = true;
        adapt(sample);
      }
      sample.angle = s.calibration.apply(sample.x, sample.y, s.temperature_c);
    }
    if (!sample.angle.ok()) fault = SampleFault::kRadius;
  }
  if (fault != SampleFault::kNone) {
    count_fault(fault);
    return false;
  }
  // Plausibility: no faster than max_rate since the last valid frame. After a gap too long to
  // judge, continuity is re-checked by the turn tracker instead. The step limit takes the longer of
  // the sender's and the loop's view of the gap, so neither bunched receive times nor a
  // mis-declared cycle raise a false fault.
  const AngleState& a = s.angle;
  const double gap_s = static_cast<double>(std::max(s.sender_clock.sender_time_ns() - a.last_valid_sender_ns,
                                                    now_ns - a.last_valid_ns)) *
                       1e-9;
  sample.gap_beyond_half_turn = gap_s * config_.max_rate_deg_s > 180.0;
  const bool long_gap = !a.have_valid || sample.gap_beyond_half_turn;
  if (a.have_valid && long_gap) s.angle.tracker.mark_gap(gap_s * config_.max_rate_deg_s);
  // The first accepted estimate of an uncalibrated sensor moves its angle at once (the raw atan2's
  // error, under 180°): that step is the calibration's, not the shaft's.
  const bool calibration_step = a.calibration_engaged;
  s.angle.calibration_engaged = false;
  if (!long_gap && !calibration_step && !Plausibility::step_plausible(sample.angle.angle_deg, a.last_single_deg, gap_s,
                                                 config_.max_rate_deg_s, config_.step_tolerance_deg)) {
    count_fault(SampleFault::kStep);
    return false;
  }
  return true;
}

inline void SensorPipeline::use_sample(const Sample& sample, std::int64_t now_ns) noexcept {
  RuntimeState& s = state_;
  AngleState& a = s.angle;
  const double single_deg = sample.angle.angle_deg;
  if (!sample.estimator_fed) adapt(sample);
  const TurnTracker::Update turn = a.tracker.update(single_deg);
  // The shaft's rate, from the single-turn angle unwrapped frame to frame: it runs whether the turn
  // is known or not, and zero changes and turn re-bases do not move it. A gap too long to unwrap
  // across starts it again.
  if (!a.shaft_tracked || sample.gap_beyond_half_turn) {
    a.shaft_rate.reset();
    a.shaft_unwrapped_deg = single_deg;
    a.shaft_tracked = true;
  } else {
    a.shaft_unwrapped_deg += wrap_angle_deg(single_deg - a.last_single_deg);
  }
  const double shaft_rate_deg_s = a.shaft_rate.add(s.sender_clock.sender_time_ns(), a.shaft_unwrapped_deg);
  if (turn.settled_by_policy) a.turn_reset_unpublished = true;
  a.last_single_deg = single_deg;
  a.last_valid_ns = now_ns;
  a.last_valid_sender_ns = s.sender_clock.sender_time_ns();
  a.last_sample_valid = true;
  if (!turn.turn_unknown || turn.settled_by_policy) {
    a.last_angle_deg = turn.angle_deg - a.zero_offset_deg;
    a.last_rate_deg_s = shaft_rate_deg_s;
    a.have_valid = true;
  }
  // The turn is written with the next periodic write (a restart after an unclean stop never
  // trusts it; a clean stop writes the exact one): no write per turn or per degree.
  if (turn.turn_changed || turn.settled_by_policy) mark_persist(false);
  ++s.counters.used;
}

inline void SensorPipeline::adapt(const Sample& sample) noexcept {
  RuntimeState& s = state_;
  const bool was_calibrated = s.calibration.calibrated();
  if (s.calibration.adapt(sample.x, sample.y, s.temperature_c)) {
    if (!was_calibrated) s.angle.calibration_engaged = true;
    ++s.counters.online_updates;
    s.params_changed = true;
    mark_persist(false);
  }
}

bool SensorPipeline::stale(std::int64_t now_ns) const noexcept {
  if (!state_.angle.have_valid) return true;
  return now_ns - state_.angle.last_valid_ns > state_.sender_clock.input_timeout_ns(config_.stale_timeout_cycles);
}

// ANGLE_OUT in the output buffer's next slot (no copy of the 64-byte frame). Without room (never,
// by its capacity) it is built all the same, so flags and counters move on, and counted dropped.
void SensorPipeline::emit_angle(std::int64_t time_ns, std::int64_t now_ns, OutputBuffer& out) noexcept {
  protocol::Frame* slot = out.next_slot();
  if (slot == nullptr) {
    emit_angle_without_room(time_ns, now_ns);
  } else if (build_angle(time_ns, now_ns, *slot) == AngleFrame::kBuilt) {
    out.commit();
    ++state_.counters.sent;
  }
}

void SensorPipeline::emit_angle_without_room(std::int64_t time_ns, std::int64_t now_ns) noexcept {
  protocol::Frame frame;
  if (build_angle(time_ns, now_ns, frame) == AngleFrame::kBuilt) ++state_.counters.dropped;
}

// ANGLE_OUT at `time_ns` (its input's receive time, or its due time) with the flags of `now_ns`.
// A value the message cannot carry (beyond a signal's range) is never flagged valid; a message
// without a validity signal (an OEM frame) is not sent at all unless valid: a receiver treats a
// missing frame as a fault, a wrong value it cannot see.
SensorPipeline::AngleFrame SensorPipeline::build_angle(std::int64_t time_ns, std::int64_t now_ns,
                                                       protocol::Frame& frame) noexcept {
  RuntimeState& s = state_;
  AngleState& a = s.angle;
  if (!roles_->prepare(MessageSlot::kAngleOut, frame)) return AngleFrame::kUnbound;
  frame.timestamp_ns = time_ns;
  const bool stale_now = s.schedule.period_ns(CyclicStream::kAngle) > 0 && stale(now_ns);
  const bool turn_unknown = a.tracker.turn_unknown() || a.turn_reset_unpublished;
  // Not calibrated (no EOL set, no accepted online estimate yet): the raw atan2 may be degrees off.
  const bool calibrated = s.calibration.calibrated();
  bool valid = a.have_valid && a.last_sample_valid && !turn_unknown && !stale_now && calibrated;
  const auto payload = frame.payload();
  protocol::ResolvedRoles::FrameWriter writer(*roles_, MessageSlot::kAngleOut, payload);
  a.angle_saturated =
      writer.write(Role::kAngle, a.have_valid ? a.last_angle_deg : 0.0) == protocol::WriteStatus::kSaturated;
  const bool rate_saturated =
      writer.write(Role::kAngleRate, a.have_valid && valid ? a.last_rate_deg_s : 0.0) == protocol::WriteStatus::kSaturated;
  if (a.angle_saturated || rate_saturated) {
    valid = false;
    ++s.counters.saturated;
  }
  if (!valid && !has_validity_signal_) {
    ++s.counters.withheld;
    return AngleFrame::kWithheld;  // the turn re-base stays unpublished until a frame goes out
  }
  a.turn_reset_unpublished = false;
  writer.write(Role::kAngleValid, valid);
  writer.write(Role::kCalibrated, calibrated);
  writer.write(Role::kOnlineActive, s.calibration.online_active());
  writer.write(Role::kSignalFault, a.signal_fault);
  writer.write(Role::kInputStale, stale_now);
  writer.write(Role::kInputError, s.input_error.active(now_ns));
  writer.write(Role::kTurnUnknown, turn_unknown);
  writer.finish();
  s.sealers[static_cast<std::size_t>(MessageSlot::kAngleOut)].seal(payload);
  return AngleFrame::kBuilt;
}

void SensorPipeline::seal_and_push(MessageSlot slot, protocol::Frame& frame, OutputBuffer& out) noexcept {
  state_.sealers[static_cast<std::size_t>(slot)].seal(frame.payload());
  if (!out.push(frame)) ++state_.counters.dropped;
}

void SensorPipeline::process_command_frame(const protocol::Frame& frame, std::int64_t now_ns, OutputBuffer& out) noexcept {
  RuntimeState& s = state_;
  ++s.counters.commands;
  const CommandRequest request = s.commands.receive(*roles_, frame, config_.commands_enabled, now_ns);
  const std::int64_t ack_ns = to_microsecond_grid(frame.timestamp_ns);
  CommandResult result = request.refused ? request.refusal : CommandResult::kDone;
  if (!request.refused && request.command != Command::kNop) result = check_command(request.command, now_ns);
  if (result == CommandResult::kDone && request.command != Command::kNop) {
    const bool save = request.command == Command::kSave;
    if (save) mark_persist(false);  // the state SAVE writes
    const CommandWrite write = s.command_in_flight ? CommandWrite::kBusy
                               : command_writer_  ? command_writer_(command_writer_context_, *this, request.freshness, save)
                                                  : CommandWrite::kNoStore;
    if (write == CommandWrite::kPosted) {
      s.command_in_flight = request;  // answered by complete_command()
      return;
    }
    result = write == CommandWrite::kBusy ? CommandResult::kRefusedBusy
             : save                       ? CommandResult::kFailedStore
                                          : execute(request.command, now_ns);
  }
  if (result != CommandResult::kDone) ++s.counters.commands_refused;
  if (result == CommandResult::kRefusedAuth) ++s.counters.commands_refused_auth;
  // A stranger's frames (bad MAC or E2E) get few answers: a flood is not echoed onto the bus.
  if (result == CommandResult::kRefusedAuth || result == CommandResult::kRefusedE2e) {
    if (!s.commands.take_auth_refusal_ack(now_ns)) {
      ++s.counters.acks_suppressed;
      return;
    }
  }
  send_ack(request, result, ack_ns, out);
}

void SensorPipeline::complete_command(bool durable, std::int64_t now_ns, OutputBuffer& out) noexcept {
  RuntimeState& s = state_;
  if (!s.command_in_flight) return;
  const CommandRequest request = *s.command_in_flight;
  s.command_in_flight.reset();
  now_ns = to_microsecond_grid(now_ns);
  CommandResult result = CommandResult::kFailedStore;
  if (durable) result = request.command == Command::kSave ? CommandResult::kDone : execute(request.command, now_ns);
  if (result != CommandResult::kDone) ++s.counters.commands_refused;
  send_ack(request, result, now_ns, out);
}

void SensorPipeline::send_ack(const CommandRequest& request, CommandResult result, std::int64_t time_ns,
                              OutputBuffer& out) noexcept {
  protocol::Frame ack;
  if (!state_.commands.ack(*roles_, request, result, ack)) return;
  ack.timestamp_ns = time_ns;
  seal_and_push(MessageSlot::kCalibAck, ack, out);
  if (state_.params_changed) emit_all_params_pages(ack.timestamp_ns, out);
}

CommandResult SensorPipeline::check_command(Command command, std::int64_t now_ns) const noexcept {
  const AngleState& a = state_.angle;
  switch (command) {
    case Command::kSave:
      return CommandResult::kDone;
    case Command::kResetOnline:
      if (!state_.calibration.has_eol()) return CommandResult::kRefusedNoEolSet;
      [[fallthrough]];
    case Command::kSetZero:
    case Command::kClearZero:
      // A valid sample must be recent; not stale(), which also needs a published angle: after a
      // restart with TURN_UNKNOWN none was ever published, and SET_ZERO is what settles it.
      if (!a.last_sample_valid ||
          now_ns - a.last_valid_ns > state_.sender_clock.input_timeout_ns(config_.stale_timeout_cycles)) {
        return CommandResult::kRefusedNoValidAngle;
      }
      // The shaft's rate, not ANGLE_RATE: that is 0 while the turn is unknown. A zero or an online
      // reset taken while the shaft turns lands wherever the shaft happens to be.
      if (std::fabs(a.shaft_rate.rate_deg_s()) >= config_.set_zero_max_rate_deg_s) {
        return CommandResult::kRefusedRateTooHigh;
      }
      return CommandResult::kDone;
    default:
      return CommandResult::kRefusedUnknownCommand;
  }
}

void SensorPipeline::set_zero() noexcept {
  AngleState& a = state_.angle;
  if (a.tracker.turn_unknown()) a.tracker.rebase(a.last_single_deg);
  a.zero_offset_deg = a.tracker.state().angle_deg;
  a.last_angle_deg = 0.0;
  a.last_rate_deg_s = a.shaft_rate.rate_deg_s();
  a.have_valid = true;
}

CommandResult SensorPipeline::execute(Command command, std::int64_t now_ns) noexcept {
  AngleState& a = state_.angle;
  if (command == Command::kNop) return CommandResult::kDone;
  if (const CommandResult guard = check_command(command, now_ns); guard != CommandResult::kDone) return guard;
  switch (command) {
    case Command::kSetZero:
      set_zero();
      break;
    case Command::kClearZero:
      a.last_angle_deg += a.zero_offset_deg;
      a.zero_offset_deg = 0.0;
      break;
    case Command::kResetOnline:
      if (!state_.calibration.reset_online()) return CommandResult::kRefusedNoEolSet;
      break;
    default:
      return CommandResult::kRefusedUnknownCommand;  // SAVE is the owner's write
  }
  state_.params_changed = true;
  mark_persist(true);
  return CommandResult::kDone;
}

void SensorPipeline::mark_persist(bool urgent) noexcept {
  RuntimeState& s = state_;
  const TurnState turn = s.angle.tracker.state();
  s.persist.turn_count = turn.turn_count;
  s.persist.angle_deg = turn.angle_deg;
  s.persist.zero_offset_deg = s.angle.zero_offset_deg;
  s.persist.online = s.calibration.online();
  ++s.persist.generation;
  if (urgent) s.persist.urgent_generation = s.persist.generation;
}

calib::SensorCalibration SensorPipeline::calibration_for_store(bool clean_stop) const {
  const AngleState& a = state_.angle;
  calib::SensorCalibration calibration = state_.calibration.stored();
  const TurnState turn = a.tracker.state();
  calibration.turn_count = turn.turn_count;
  calibration.angle_deg = turn.angle_deg;
  calibration.zero_offset_deg = a.zero_offset_deg;
  calibration.has_turn_state = true;  // a gateway held the store: it is no longer fresh from calibrate
  calibration.clean_stop = clean_stop && a.tracker.has_angle() && !a.tracker.turn_unknown() && !a.turn_reset_unpublished;
  calibration.radius_band = {config_.radius_min, config_.radius_max};
  if (state_.calibration.has_corrector()) calibration.online = state_.calibration.online();
  if (!state_.calibration.has_eol()) calibration.eol.clear();
  return calibration;
}

void SensorPipeline::on_tick(std::int64_t now_ns, OutputBuffer& out) noexcept {
  RuntimeState& s = state_;
  now_ns = to_microsecond_grid(now_ns);
  if (!s.schedule.started()) {
    s.schedule.start(now_ns);
    return;
  }
  std::int64_t due_ns = 0;
  if (s.schedule.take_due(CyclicStream::kAngle, now_ns, due_ns)) {
    const bool stale_now = stale(now_ns);
    if (stale_now && !s.angle.was_stale && s.angle.have_valid) ++s.counters.input_timeouts;
    s.angle.was_stale = stale_now;
    emit_angle(due_ns, due_ns, out);  // its flags as of its due time (a replay ticks exactly then)
  }
  if (s.schedule.take_due(CyclicStream::kStatus, now_ns, due_ns)) emit_status_page(due_ns, out);
  if (s.schedule.take_due(CyclicStream::kParams, now_ns, due_ns)) {
    if (s.params_changed) {
      emit_all_params_pages(due_ns, out);
    } else {
      emit_params_page(due_ns, s.pages.next_params_page(), out);
    }
  }
}

void SensorPipeline::emit_status_page(std::int64_t now_ns, OutputBuffer& out) noexcept {
  const RuntimeState& s = state_;
  StatusReport report;
  report.calib_source = s.calibration.source();
  report.bus_state = s.bus_state;
  report.online_quality = s.calibration.quality();
  report.temperature_c = s.temperature_c;
  report.received = s.counters.received;
  report.sent = s.counters.sent;
  report.dropped = s.counters.dropped;
  report.signal_faults = s.counters.signal_faults;
  report.input_timeouts = s.counters.input_timeouts;
  report.input_saturated = s.counters.input_saturated;
  report.withheld = s.counters.withheld;
  report.input_e2e = input_e2e_counters();
  report.uptime_s = (now_ns - s.schedule.start_ns()) / 1'000'000'000;
  report.store_writes = s.counters.store_writes;
  report.store_failures = s.counters.store_failures;
  protocol::Frame frame;
  if (!state_.pages.next_status(*roles_, report, frame)) return;
  frame.timestamp_ns = now_ns;
  seal_and_push(MessageSlot::kGwStatus, frame, out);
}

void SensorPipeline::emit_params_page(std::int64_t now_ns, int page, OutputBuffer& out) noexcept {
  ParamsReport report;
  report.calib_source = state_.calibration.source();
  report.params = state_.calibration.params_at(state_.temperature_c);
  report.zero_offset_deg = state_.angle.zero_offset_deg;
  report.temperature_c = state_.calibration.table_temperature_c(state_.temperature_c);
  protocol::Frame frame;
  if (!StatusPages::params(*roles_, page, report, frame)) return;
  frame.timestamp_ns = now_ns;
  seal_and_push(MessageSlot::kCalibParams, frame, out);
}

void SensorPipeline::emit_all_params_pages(std::int64_t now_ns, OutputBuffer& out) noexcept {
  for (int page = 0; page < kParamsPages; ++page) emit_params_page(now_ns, page, out);
  state_.params_changed = false;
}

}  // namespace anglegw::gateway
