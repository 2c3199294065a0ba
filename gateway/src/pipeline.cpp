#include "anglegw/gateway/pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace anglegw::gateway {

using protocol::MessageSlot;
using protocol::Role;

namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr int kStatusPages = 6;
constexpr int kParamsPages = 7;
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
// Persist the angle when it moved this far from the stored one, so a restart at rest always
// finds it within the ±90° continuity window.
constexpr double kPersistAngleStepDeg = 30.0;

// Both modes work in whole microseconds (candump resolution): live and replay agree.
std::int64_t to_microsecond_grid(std::int64_t timestamp_ns) { return timestamp_ns / 1000 * 1000; }

std::int64_t period_ns(double configured_ms, const protocol::BoundMessage* message) {
  if (configured_ms > 0) return static_cast<std::int64_t>(configured_ms * 1e6);
  if (message && message->message && message->message->cycle_time_ms && *message->message->cycle_time_ms > 0) {
    return static_cast<std::int64_t>(*message->message->cycle_time_ms) * kNsPerMs;
  }
  return 0;
}

}  // namespace

SensorPipeline::SensorPipeline(const config::SensorConfig& config, const protocol::ResolvedRoles& roles)
    : config_(config),
      roles_(&roles),
      input_error_(static_cast<std::int64_t>(config.input_error_hold_ms * 1e6)),
      tracker_(config.turn_unknown_policy),
      shaft_rate_(static_cast<std::int64_t>(config.rate_window_ms * 1e6)) {}

Result<SensorPipeline, Error> SensorPipeline::create(const config::SensorConfig& config,
                                                           const protocol::ResolvedRoles& roles,
                                                           const std::optional<calib::SensorCalibration>& stored) {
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

  protocol::E2eConfig input_e2e = pipeline.input_->e2e;
  input_e2e.max_delta = static_cast<std::uint8_t>(config.counter_max_delta);
  const std::int64_t input_cycle_ns = period_ns(config.input_cycle_ms, pipeline.input_);
  if (input_cycle_ns > 0) pipeline.input_period_ns_ = input_cycle_ns;
  pipeline.configured_period_ns_ = pipeline.input_period_ns_;
  // The input timeout follows the measured cycle (input_timeout_ns()), so the E2E checker's own
  // fixed timeout is off: the pipeline resynchronises it after a timeout.
  input_e2e.timeout_ns = 0;
  pipeline.input_checker_ = protocol::E2eChecker(input_e2e);
  if (pipeline.command_) pipeline.command_checker_ = protocol::E2eChecker(pipeline.command_->e2e);
  for (std::size_t slot = 0; slot < protocol::kMessageSlotCount; ++slot) {
    if (const auto* bound = roles.message(static_cast<MessageSlot>(slot))) {
      pipeline.sealers_[slot] = protocol::E2eSealer(bound->e2e);
    }
  }

  if (config.mode == config::OutputMode::kCyclic) {
    pipeline.angle_period_ns_ = period_ns(config.cycle_ms, roles.message(MessageSlot::kAngleOut));
    if (pipeline.angle_period_ns_ <= 0) pipeline.angle_period_ns_ = 10 * kNsPerMs;
  }
  pipeline.status_period_ns_ = period_ns(config.status_cycle_ms, roles.message(MessageSlot::kGwStatus));
  pipeline.params_period_ns_ = period_ns(config.params_cycle_ms, roles.message(MessageSlot::kCalibParams));
  pipeline.temperature_c_ = config.default_temperature_c;

  if (stored) {
    pipeline.stored_ = *stored;
    pipeline.zero_offset_deg_ = stored->zero_offset_deg;
    pipeline.has_eol_ = !stored->eol.empty();
    if (stored->has_turn_state) {
      pipeline.tracker_.restore({stored->turn_count, stored->angle_deg});
      pipeline.last_persisted_angle_deg_ = stored->angle_deg;
    }
    if (pipeline.has_eol_) {
      calib::CalibrationSet set = stored->to_set();
      set.zero_offset_deg = 0.0;  // the zero is applied after unwrapping (multi-turn)
      set.radius_band = {config.radius_min, config.radius_max};
      auto corrector = calib::Corrector::create(set);
      if (!corrector) return unexpected(Error::bad_data("calibration store: " + corrector.error().message));
      pipeline.corrector_.emplace(std::move(corrector.value()));
      if (config.online == config::OnlineMethod::kRls) pipeline.rls_.emplace(set);
      if (config.online == config::OnlineMethod::kMinMax) pipeline.minmax_.emplace(set);
    }
  }
  pipeline.stored_.sensor_id = std::to_string(config.number);
  pipeline.persist_.turn_count = pipeline.tracker_.state().turn_count;
  pipeline.persist_.angle_deg = pipeline.tracker_.state().angle_deg;
  pipeline.persist_.zero_offset_deg = pipeline.zero_offset_deg_;
  pipeline.persist_.online = pipeline.corrector_ ? pipeline.corrector_->online() : calib::OnlineState{};
  return pipeline;
}

bool SensorPipeline::accepts(const protocol::Frame& frame) const noexcept {
  const protocol::FrameKey key{frame.id, frame.extended};
  return key == input_->key() || (command_ && key == command_->key());
}

bool SensorPipeline::calibrated() const noexcept {
  return has_eol_ || (corrector_ && corrector_->online().valid);
}

CalibSource SensorPipeline::calib_source() const noexcept {
  const bool online = corrector_ && corrector_->online().valid;
  if (has_eol_) return online ? CalibSource::kEolOnline : CalibSource::kEol;
  return online ? CalibSource::kOnline : CalibSource::kNone;
}

void SensorPipeline::on_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept {
  if (frame.is_error() || frame.is_rtr()) return;
  const protocol::FrameKey key{frame.id, frame.extended};
  if (start_ns_ < 0) {
    start_ns_ = to_microsecond_grid(frame.timestamp_ns);
    next_angle_ns_ = start_ns_ + angle_period_ns_;
    next_status_ns_ = start_ns_ + status_period_ns_;
    next_params_ns_ = start_ns_ + params_period_ns_;
  }
  if (key == input_->key()) {
    process_sensor_frame(frame, out);
  } else if (command_ && key == command_->key()) {
    process_command_frame(frame, out);
  }
}

bool SensorPipeline::ensure_corrector(double x, double y) noexcept {
  if (corrector_) return true;
  // Uncalibrated: normalise by the first sample's radius so the radius band and the online
  // estimators work in the same units as with an EOL set.
  const double radius = std::hypot(x, y);
  if (!std::isfinite(radius) || radius <= 0.0) return false;
  calib::CalibrationSet set;
  calib::TemperaturePoint point;
  point.temperature_c = temperature_c_;
  point.params.amplitude_x = radius;
  point.params.amplitude_y = radius;
  set.points.push_back(point);  // once, at the first frame of an uncalibrated sensor
  set.radius_band = {config_.radius_min, config_.radius_max};
  auto corrector = calib::Corrector::create(set);
  if (!corrector) return false;
  corrector_.emplace(std::move(corrector.value()));
  stored_.eol.clear();
  if (config_.online == config::OnlineMethod::kRls) rls_.emplace(set);
  if (config_.online == config::OnlineMethod::kMinMax) minmax_.emplace(set);
  return true;
}

void SensorPipeline::online_add(double x, double y, double temperature_c) noexcept {
  calib::OnlineUpdate update;
  const calib::OnlineState* state = nullptr;
  if (rls_) {
    update = rls_->add(x, y, temperature_c);
    state = &rls_->state();
  } else if (minmax_) {
    update = minmax_->add(x, y, temperature_c);
    state = &minmax_->state();
  } else {
    return;
  }
  if (update.updated && state->valid) {
    corrector_->set_online(*state);
    online_quality_ = update.quality;
    ++counters_.online_updates;
    params_changed_ = true;
    mark_persist(false);
  }
}

protocol::E2eCounters SensorPipeline::input_e2e_counters() const noexcept {
  protocol::E2eCounters e2e = input_checker_.counters();
  e2e.resync += counters_.timeout_resyncs;
  return e2e;
}

PipelineCounters SensorPipeline::counters() const noexcept {
  PipelineCounters c = counters_;
  c.e2e = input_e2e_counters();
  c.command_e2e = command_checker_.counters();
  return c;
}

void SensorPipeline::process_sensor_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept {
  const std::int64_t now_ns = to_microsecond_grid(frame.timestamp_ns);
  ++counters_.received;
  // The first frame after a gap the counter cannot explain resynchronises it: accepted, counted
  // and flagged.
  const std::int64_t gap_limit_ns = counter_gap_limit_ns();
  const bool timed_out = last_accepted_rx_ns_ >= 0 && gap_limit_ns > 0 && now_ns - last_accepted_rx_ns_ > gap_limit_ns;
  if (timed_out) input_checker_.reset();
  const protocol::E2eResult e2e = input_checker_.check(frame.payload(), now_ns);
  if (timed_out && e2e.accepted()) {
    ++counters_.timeout_resyncs;
    input_error_.trigger(now_ns);
  }
  input_error_.update(e2e.status, now_ns);
  signal_fault_ = false;
  last_sample_valid_ = false;

  if (e2e.accepted()) {
    advance_sender_clock(e2e, now_ns);
    Sample sample;
    if (check_sample(frame.payload(), now_ns, sample)) {
      use_sample(sample, now_ns);
    } else {
      signal_fault_ = true;
      ++counters_.signal_faults;
    }
  }
  if (was_stale_) was_stale_ = false;
  if (angle_period_ns_ == 0) emit_angle(now_ns, out);
}

inline bool SensorPipeline::check_sample(std::span<const std::uint8_t> payload, std::int64_t now_ns, Sample& sample) noexcept {
  // The bool form of read(): no std::optional on the frame path (see roles.hpp).
  double status = 0.0;
  const bool has_x = roles_->read(Role::kRawX, payload, sample.x);
  const bool has_y = roles_->read(Role::kRawY, payload, sample.y);
  (void)roles_->read(Role::kTemperature, payload, temperature_c_);  // kept when absent
  const bool has_status = roles_->read(Role::kSensorStatus, payload, status);
  if (!has_x || !has_y) return false;
  unchanged_frames_ = (sample.x == last_x_ && sample.y == last_y_) ? unchanged_frames_ + 1 : 0;
  last_x_ = sample.x;
  last_y_ = sample.y;
  if (config_.stuck_frames > 0 && unchanged_frames_ >= config_.stuck_frames) {
    ++counters_.stuck_faults;
    return false;
  }
  if (has_status && status != 0.0) {
    ++counters_.status_faults;
    return false;
  }
  if (!ensure_corrector(sample.x, sample.y)) {
    ++counters_.radius_faults;
    return false;
  }
  sample.angle = corrector_->apply(sample.x, sample.y, temperature_c_);
  if (!sample.angle.ok()) {
    ++counters_.radius_faults;
    return false;
  }
  // Plausibility: no faster than max_rate since the last valid frame. After a gap too long to
  // judge, continuity is re-checked by the turn tracker instead. The step limit takes the longer of
  // the sender's and the receiver's view of the gap, so neither bunched receive times nor a
  // mis-declared cycle raise a false fault.
  const double gap_s =
      static_cast<double>(std::max(sender_time_ns_ - last_valid_sender_ns_, now_ns - last_valid_ns_)) * 1e-9;
  sample.gap_beyond_half_turn = gap_s * config_.max_rate_deg_s > 180.0;
  const bool long_gap = !have_valid_ || sample.gap_beyond_half_turn;
  if (have_valid_ && long_gap) tracker_.mark_gap();
  if (!long_gap) {
    const double step = std::fabs(wrap_angle_deg(sample.angle.angle_deg - last_single_deg_));
    if (step > config_.max_rate_deg_s * gap_s + config_.step_tolerance_deg) {
      ++counters_.step_faults;
      return false;
    }
  }
  return true;
}

inline void SensorPipeline::use_sample(const Sample& sample, std::int64_t now_ns) noexcept {
  const double single_deg = sample.angle.angle_deg;
  online_add(sample.x, sample.y, temperature_c_);
  const TurnTracker::Update turn = tracker_.update(single_deg);
  // The shaft's rate, from the single-turn angle unwrapped frame to frame: it runs whether the turn
  // is known or not, and zero changes and turn re-bases do not move it. A gap too long to unwrap
  // across starts it again.
  if (!shaft_tracked_ || sample.gap_beyond_half_turn) {
    shaft_rate_.reset();
    shaft_unwrapped_deg_ = single_deg;
    shaft_tracked_ = true;
  } else {
    shaft_unwrapped_deg_ += wrap_angle_deg(single_deg - last_single_deg_);
  }
  const double shaft_rate_deg_s = shaft_rate_.add(sender_time_ns_, shaft_unwrapped_deg_);
  if (turn.settled_by_policy) turn_reset_unpublished_ = true;
  last_single_deg_ = single_deg;
  last_valid_ns_ = now_ns;
  last_valid_sender_ns_ = sender_time_ns_;
  last_sample_valid_ = true;
  if (!turn.turn_unknown || turn.settled_by_policy) {
    last_angle_deg_ = turn.angle_deg - zero_offset_deg_;
    last_rate_deg_s_ = shaft_rate_deg_s;
    have_valid_ = true;
  }
  if (turn.turn_changed || turn.settled_by_policy ||
      std::fabs(tracker_.state().angle_deg - last_persisted_angle_deg_) > kPersistAngleStepDeg) {
    mark_persist(true);
  }
  ++counters_.used;
}

void SensorPipeline::advance_sender_clock(const protocol::E2eResult& e2e, std::int64_t now_ns) noexcept {
  const bool has_counter = input_checker_.config().counter.present();
  // Continuity by the counter: the frames since the last accepted one are known exactly.
  const bool continuous = has_counter && last_accepted_rx_ns_ >= 0 &&
                          (e2e.status == protocol::E2eStatus::kOk || e2e.status == protocol::E2eStatus::kLost);
  const std::int64_t steps = 1 + e2e.lost;
  if (last_accepted_rx_ns_ < 0) {
    sender_time_ns_ = now_ns;
  } else if (continuous) {
    sender_time_ns_ += steps * input_period_ns_;
  } else {
    sender_time_ns_ += std::max(now_ns - last_accepted_rx_ns_, input_period_ns_);
  }
  // Measure the cycle over about a second of frames (lost ones included): bursts and jitter average
  // out, and a sender faster or slower than its DBC's GenMsgCycleTime is followed. A pause longer
  // than that second restarts the measurement.
  if (!period_measured_ && last_accepted_rx_ns_ >= 0) {
    startup_interval_ns_ = std::max(startup_interval_ns_, now_ns - last_accepted_rx_ns_);
  }
  if (last_accepted_rx_ns_ < 0 || now_ns - last_accepted_rx_ns_ > 1'000'000'000) {
    period_anchor_ns_ = now_ns;
    period_anchor_frames_ = 0;
  } else {
    period_anchor_frames_ += continuous ? steps : 1;
    // A first estimate after 20 frames, then one per second.
    const bool first = !period_measured_ && period_anchor_frames_ >= 20 && now_ns - period_anchor_ns_ >= 20'000'000;
    if (first || now_ns - period_anchor_ns_ >= 1'000'000'000) {
      period_measured_ = true;
      input_period_ns_ = std::max<std::int64_t>((now_ns - period_anchor_ns_) / period_anchor_frames_, 1000);
      period_anchor_ns_ = now_ns;
      period_anchor_frames_ = 0;
    }
  }
  last_accepted_rx_ns_ = now_ns;
}

void SensorPipeline::emit_angle(std::int64_t now_ns, OutputBuffer& out) noexcept {
  // Built in the output buffer's next slot (no copy of the 64-byte frame). When the buffer is
  // full it is built all the same, so the counters and flags advance as before, but not sent.
  const bool has_room = out.count < OutputBuffer::kCapacity;
  protocol::Frame& frame = has_room ? out.frames[out.count] : unsent_angle_frame_;
  if (!roles_->prepare(MessageSlot::kAngleOut, frame)) return;
  frame.timestamp_ns = now_ns;
  const bool stale_now = angle_period_ns_ > 0 && stale(now_ns);
  const bool turn_unknown = tracker_.turn_unknown() || turn_reset_unpublished_;
  turn_reset_unpublished_ = false;
  bool valid = have_valid_ && last_sample_valid_ && !turn_unknown && !stale_now;
  const auto payload = frame.payload();
  protocol::ResolvedRoles::FrameWriter composer(*roles_, MessageSlot::kAngleOut, payload);
  angle_saturated_ = composer.write(Role::kAngle, have_valid_ ? last_angle_deg_ : 0.0) ==
                     protocol::WriteStatus::kSaturated;
  if (angle_saturated_) {
    valid = false;
    ++counters_.saturated;
  }
  const double rate = have_valid_ && valid ? last_rate_deg_s_ : 0.0;
  composer.write(Role::kAngleRate, rate);
  composer.write(Role::kAngleValid, valid);
  composer.write(Role::kCalibrated, calibrated());
  composer.write(Role::kOnlineActive, corrector_ && corrector_->online().valid && (rls_ || minmax_));
  composer.write(Role::kSignalFault, signal_fault_);
  composer.write(Role::kInputStale, stale_now);
  composer.write(Role::kInputError, input_error_.active(now_ns));
  composer.write(Role::kTurnUnknown, turn_unknown);
  composer.finish();
  sealers_[static_cast<std::size_t>(MessageSlot::kAngleOut)].seal(payload);
  if (has_room) {
    ++out.count;
    ++counters_.sent;
  }
}

std::int64_t SensorPipeline::input_timeout_ns() const noexcept {
  const std::int64_t cycle = std::max(configured_period_ns_, input_period_ns_);
  return static_cast<std::int64_t>(config_.stale_timeout_cycles * static_cast<double>(cycle));
}

std::int64_t SensorPipeline::counter_gap_limit_ns() const noexcept {
  // Up to max_delta missing frames are what the counter reports by itself; a longer silence may
  // hide a wrap-around. Half a cycle of margin keeps jitter from turning a report into a resync.
  // Until one interval has been seen the cycle is unknown (the DBC's may be wrong): the counter
  // alone judges.
  const std::int64_t cycle = period_measured_ ? input_period_ns_ : startup_interval_ns_;
  if (cycle <= 0) return 0;
  return static_cast<std::int64_t>((input_checker_.config().max_delta + 1.5) * static_cast<double>(cycle));
}

bool SensorPipeline::stale(std::int64_t now_ns) const noexcept {
  if (!have_valid_) return true;
  return now_ns - last_valid_ns_ > input_timeout_ns();
}

void SensorPipeline::process_command_frame(const protocol::Frame& frame, OutputBuffer& out) noexcept {
  const std::int64_t now_ns = to_microsecond_grid(frame.timestamp_ns);
  ++counters_.commands;
  const protocol::E2eResult e2e = command_checker_.check(frame.payload(), now_ns);
  const double command_value = roles_->read(Role::kCommand, frame.payload()).value_or(-1.0);
  const double sequence = roles_->read(Role::kCommandSequence, frame.payload()).value_or(0.0);
  CommandResult result = CommandResult::kDone;
  if (!e2e.accepted()) {
    result = CommandResult::kRefusedE2e;
  } else if (!config_.commands_enabled) {
    result = CommandResult::kRefusedDisabled;
  } else if (command_value < 0 || command_value > 255) {
    result = CommandResult::kRefusedUnknownCommand;
  } else {
    result = execute(static_cast<Command>(static_cast<int>(command_value)), now_ns);
  }
  if (result != CommandResult::kDone) ++counters_.commands_refused;

  protocol::Frame ack;
  if (!roles_->prepare(MessageSlot::kCalibAck, ack)) return;
  ack.timestamp_ns = now_ns;
  const auto payload = ack.payload();
  roles_->write(Role::kAckCommand, std::clamp(command_value, 0.0, 255.0), payload);
  roles_->write(Role::kAckSequence, sequence, payload);
  roles_->write(Role::kAckResult, static_cast<double>(static_cast<int>(result)), payload);
  sealers_[static_cast<std::size_t>(MessageSlot::kCalibAck)].seal(payload);
  out.push(ack);
  if (params_changed_) {
    for (int page = 0; page < kParamsPages; ++page) emit_params_page(now_ns, page, out);
    params_changed_ = false;
  }
}

CommandResult SensorPipeline::execute(Command command, std::int64_t now_ns) noexcept {
  switch (command) {
    case Command::kNop:
      return CommandResult::kDone;
    case Command::kSetZero: {
      // A valid sample must be recent; not stale(), which also needs a published angle: after a
      // restart with TURN_UNKNOWN none was ever published, and SET_ZERO is what settles it.
      if (!last_sample_valid_ || now_ns - last_valid_ns_ > input_timeout_ns()) return CommandResult::kRefusedNoValidAngle;
      // The shaft's rate, not ANGLE_RATE: that is 0 while the turn is unknown.
      if (std::fabs(shaft_rate_.rate_deg_s()) >= config_.set_zero_max_rate_deg_s) {
        return CommandResult::kRefusedRateTooHigh;
      }
      if (tracker_.turn_unknown()) tracker_.rebase(last_single_deg_);
      zero_offset_deg_ = tracker_.state().angle_deg;
      last_angle_deg_ = 0.0;
      last_rate_deg_s_ = shaft_rate_.rate_deg_s();
      have_valid_ = true;
      params_changed_ = true;
      mark_persist(true);
      return CommandResult::kDone;
    }
    case Command::kClearZero:
      last_angle_deg_ += zero_offset_deg_;
      zero_offset_deg_ = 0.0;
      params_changed_ = true;
      mark_persist(true);
      return CommandResult::kDone;
    case Command::kResetOnline:
      if (!corrector_) return CommandResult::kRefusedNoEolSet;
      corrector_->set_online(calib::OnlineState{});
      if (rls_) rls_->reset();
      if (minmax_) minmax_->reset();
      if (has_eol_) {
        // Back to the EOL set: fresh estimators start from it again.
        calib::CalibrationSet set = stored_.to_set();
        set.zero_offset_deg = 0.0;
        set.online = {};
        if (rls_) rls_.emplace(set);
        if (minmax_) minmax_.emplace(set);
      }
      online_quality_ = 0.0;
      params_changed_ = true;
      mark_persist(true);
      return CommandResult::kDone;
    case Command::kSave:
      mark_persist(true);
      if (!save_function_) return CommandResult::kFailedStore;
      return save_function_(save_context_, *this) ? CommandResult::kDone : CommandResult::kFailedStore;
  }
  return CommandResult::kRefusedUnknownCommand;
}

void SensorPipeline::mark_persist(bool urgent) noexcept {
  const TurnState turn = tracker_.state();
  persist_.turn_count = turn.turn_count;
  persist_.angle_deg = turn.angle_deg;
  persist_.zero_offset_deg = zero_offset_deg_;
  persist_.online = corrector_ ? corrector_->online() : calib::OnlineState{};
  ++persist_.generation;
  if (urgent) {
    persist_.urgent_generation = persist_.generation;
    last_persisted_angle_deg_ = turn.angle_deg;
  }
}

calib::SensorCalibration SensorPipeline::calibration_for_store() const {
  calib::SensorCalibration calibration = stored_;
  const TurnState turn = tracker_.state();
  calibration.turn_count = turn.turn_count;
  calibration.angle_deg = turn.angle_deg;
  calibration.zero_offset_deg = zero_offset_deg_;
  calibration.has_turn_state = tracker_.has_angle();
  calibration.radius_band = {config_.radius_min, config_.radius_max};
  if (corrector_) calibration.online = corrector_->online();
  if (!has_eol_) calibration.eol.clear();
  return calibration;
}

std::int64_t SensorPipeline::next_deadline_ns() const noexcept {
  if (start_ns_ < 0) return kNever;
  std::int64_t next = kNever;
  if (angle_period_ns_ > 0) next = std::min(next, next_angle_ns_);
  if (status_period_ns_ > 0) next = std::min(next, next_status_ns_);
  if (params_period_ns_ > 0) next = std::min(next, next_params_ns_);
  return next;
}

void SensorPipeline::on_tick(std::int64_t now_ns, OutputBuffer& out) noexcept {
  now_ns = to_microsecond_grid(now_ns);
  if (start_ns_ < 0) {
    start_ns_ = now_ns;
    next_angle_ns_ = now_ns + angle_period_ns_;
    next_status_ns_ = now_ns + status_period_ns_;
    next_params_ns_ = now_ns + params_period_ns_;
    return;
  }
  // Deadlines advance by whole periods (no drift); after a long pause only one frame is sent.
  auto advance = [now_ns](std::int64_t& next, std::int64_t period) {
    next += period;
    if (next <= now_ns) next = now_ns - (now_ns - next) % period + period;
  };
  if (angle_period_ns_ > 0 && now_ns >= next_angle_ns_) {
    const bool stale_now = stale(now_ns);
    if (stale_now && !was_stale_ && have_valid_) ++counters_.input_timeouts;
    was_stale_ = stale_now;
    emit_angle(next_angle_ns_, out);
    advance(next_angle_ns_, angle_period_ns_);
  }
  if (status_period_ns_ > 0 && now_ns >= next_status_ns_) {
    emit_status_page(next_status_ns_, out);
    advance(next_status_ns_, status_period_ns_);
  }
  if (params_period_ns_ > 0 && now_ns >= next_params_ns_) {
    if (params_changed_) {
      for (int page = 0; page < kParamsPages; ++page) emit_params_page(next_params_ns_, page, out);
      params_changed_ = false;
    } else {
      emit_params_page(next_params_ns_, params_page_, out);
      params_page_ = (params_page_ + 1) % kParamsPages;
    }
    advance(next_params_ns_, params_period_ns_);
  }
}

void SensorPipeline::emit_status_page(std::int64_t now_ns, OutputBuffer& out) noexcept {
  protocol::Frame frame;
  if (!roles_->prepare(MessageSlot::kGwStatus, frame)) return;
  frame.timestamp_ns = now_ns;
  const auto payload = frame.payload();
  const int page = status_page_;
  status_page_ = (status_page_ + 1) % kStatusPages;
  const protocol::E2eCounters e2e = input_e2e_counters();
  // Counters roll over modulo their signal width (the DBC says so).
  auto rolling = [&](Role role, std::uint64_t value) {
    const auto& bound = roles_->role(role);
    if (!bound.bound()) return;
    const auto* message = roles_->message(bound.slot);
    const unsigned bits = message->message->signals[static_cast<std::size_t>(bound.signal)].length;
    const std::uint64_t mask = bits >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
    roles_->write(role, static_cast<double>(value & mask), payload);
  };
  roles_->write(Role::kStatusPage, static_cast<double>(page), payload);
  switch (page) {
    case 0:
      roles_->write(Role::kStatusCalibSource, static_cast<double>(static_cast<int>(calib_source())), payload);
      roles_->write(Role::kBusState, static_cast<double>(static_cast<int>(bus_state_)), payload);
      roles_->write(Role::kOnlineQuality, std::clamp(online_quality_ * 100.0, 0.0, 100.0), payload);
      roles_->write(Role::kStatusTemperature, temperature_c_, payload);
      break;
    case 1:
      rolling(Role::kRxFrames, counters_.received);
      rolling(Role::kTxFrames, counters_.sent);
      break;
    case 2:
      rolling(Role::kDroppedFrames, counters_.dropped);
      rolling(Role::kLostFrames, e2e.lost_frames);
      break;
    case 3:
      rolling(Role::kRejCrc, e2e.crc_error);
      rolling(Role::kRejLength, e2e.length_error);
      rolling(Role::kRejRepeated, e2e.repeated);
      break;
    case 4:
      rolling(Role::kResyncs, e2e.resync);
      rolling(Role::kSignalFaults, counters_.signal_faults);
      rolling(Role::kInputTimeouts, counters_.input_timeouts);
      break;
    default:
      rolling(Role::kUptime, static_cast<std::uint64_t>((now_ns - start_ns_) / 1'000'000'000));
      break;
  }
  sealers_[static_cast<std::size_t>(MessageSlot::kGwStatus)].seal(payload);
  out.push(frame);
}

void SensorPipeline::emit_params_page(std::int64_t now_ns, int page, OutputBuffer& out) noexcept {
  protocol::Frame frame;
  if (!roles_->prepare(MessageSlot::kCalibParams, frame)) return;
  frame.timestamp_ns = now_ns;
  const auto payload = frame.payload();
  calib::SensorParams params;
  if (corrector_) params = corrector_->params_at(temperature_c_);
  roles_->write(Role::kCalibPage, static_cast<double>(page), payload);
  roles_->write(Role::kParamsCalibSource, static_cast<double>(static_cast<int>(calib_source())), payload);
  switch (page) {
    case 0: roles_->write(Role::kOffsetX, params.offset_x, payload); break;
    case 1: roles_->write(Role::kOffsetY, params.offset_y, payload); break;
    case 2: roles_->write(Role::kAmplitudeX, params.amplitude_x, payload); break;
    case 3: roles_->write(Role::kAmplitudeY, params.amplitude_y, payload); break;
    case 4: roles_->write(Role::kPhaseShift, params.phase_shift_deg(), payload); break;
    case 5: roles_->write(Role::kZeroOffset, zero_offset_deg_, payload); break;
    default: roles_->write(Role::kSetTemperature, temperature_c_, payload); break;
  }
  sealers_[static_cast<std::size_t>(MessageSlot::kCalibParams)].seal(payload);
  out.push(frame);
}

void SensorPipeline::adopt_runtime_state(const SensorPipeline& previous) noexcept {
  tracker_ = previous.tracker_;
  shaft_rate_ = previous.shaft_rate_;
  shaft_unwrapped_deg_ = previous.shaft_unwrapped_deg_;
  shaft_tracked_ = previous.shaft_tracked_;
  turn_reset_unpublished_ = previous.turn_reset_unpublished_;
  zero_offset_deg_ = previous.zero_offset_deg_;
  have_valid_ = previous.have_valid_;
  last_sample_valid_ = previous.last_sample_valid_;
  last_valid_ns_ = previous.last_valid_ns_;
  sender_time_ns_ = previous.sender_time_ns_;
  last_valid_sender_ns_ = previous.last_valid_sender_ns_;
  last_accepted_rx_ns_ = previous.last_accepted_rx_ns_;
  input_period_ns_ = previous.input_period_ns_;
  period_anchor_ns_ = previous.period_anchor_ns_;
  period_anchor_frames_ = previous.period_anchor_frames_;
  period_measured_ = previous.period_measured_;
  startup_interval_ns_ = previous.startup_interval_ns_;
  last_single_deg_ = previous.last_single_deg_;
  last_angle_deg_ = previous.last_angle_deg_;
  last_rate_deg_s_ = previous.last_rate_deg_s_;
  temperature_c_ = previous.temperature_c_;
  input_error_ = previous.input_error_;
  counters_ = previous.counters_;
  persist_ = previous.persist_;
  start_ns_ = previous.start_ns_;
  next_angle_ns_ = previous.next_angle_ns_;
  next_status_ns_ = previous.next_status_ns_;
  next_params_ns_ = previous.next_params_ns_;
  sealers_ = previous.sealers_;
  // The E2E history carries over only when the message's protection did not change.
  if (previous.input_->key() == input_->key()) input_checker_ = previous.input_checker_;
  if (previous.command_ && command_ && previous.command_->key() == command_->key())
    command_checker_ = previous.command_checker_;
  if (previous.corrector_ && corrector_ && !previous.has_eol_ && !has_eol_) {
    corrector_ = previous.corrector_;
  }
  if (corrector_ && previous.corrector_) corrector_->set_online(previous.corrector_->online());
  params_changed_ = true;
}

}  // namespace anglegw::gateway
